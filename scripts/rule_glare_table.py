"""Rule script: glare.csv, glare.json, glare.png, glare_sources.csv and glare_sources.png
from each eye's rows (radpano/glare.py write_table, viewer_json, polar_plot,
write_sources, source_map).

input: each eye's rows (JSON); params: stage, size (the fisheye's side), forward (the
azimuth the centre column faces), viewpoint, title, map_title; output: csv, json, png,
sources (glare_sources.csv), map (glare_sources.png); log: the worst direction of each eye.
"""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import glare  # noqa: E402


def main(sm) -> None:
    rows = [r for f in sm.input for r in json.loads(Path(f).read_text())]
    glare.write_table(rows, sm.output.csv)
    glare.write_json(glare.viewer_json(rows, sm.params.stage, int(sm.params.size),
                                       float(sm.params.forward), sm.params.viewpoint),
                     sm.output.json)
    glare.polar_plot(rows, sm.output.png, sm.params.title)
    glare.write_sources(rows, sm.output.sources)
    glare.source_map(rows, sm.output.map, sm.params.map_title, float(sm.params.forward))
    with open(sm.log[0], "w") as log:
        for eye in sorted({r["eye"] for r in rows}):
            worst = max((r for r in rows if r["eye"] == eye), key=lambda r: r["dgp"])
            print(f"{eye} eye: highest DGP {worst['dgp']:.3f} at azimuth "
                  f"{worst['azimuth_deg']:g}, elevation {worst['elevation_deg']:g} "
                  f"(Ev {worst['ev_lx']:.4g} lx)", file=log)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
