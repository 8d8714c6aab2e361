"""Rule script: a scene's octree (radpano/octree.py build_octree).

input: lum (the luminaires), scene (the scene's files), sky (config sky's file, if any); params: scene_dir, files, dark (source materials a light group's render darkens), hide (suns hidden from view rays), hide_surfaces (the small lamps' surfaces hidden);
output: the octree; log: oconv's and xform's messages, the files the scene names.
A file the scene names that Radiance would not find stops the run here, before any render,
with one message per file (no traceback).
"""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import octree  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    try:
        octree.build_octree(sm.input.lum, list(sm.params.files), sm.params.scene_dir,
                            sm.output[0], sm.log[0], dict(os.environ), list(sm.params.dark),
                            getattr(sm.input, "sky", None), list(sm.params.hide),
                            list(sm.params.hide_surfaces))
    except octree.OctreeError as exc:
        sys.exit(str(exc))
