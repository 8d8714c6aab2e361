# Lighting accuracy: how far each ambient setting, photon map and the paper's options are
# from the converged interreflection (itself checked against path tracing), at the
# reference points and a grid of directions, and what each costs; and the photon map's own
# noise in a picture beside E's anti-aliasing error. Targets `lighting` (and part of
# `accuracy`) in the Snakefile.


# Each setting traces the reference points and a grid of directions with a fresh ambient
# cache (scripts/rule_lighting.py), around the plan's own options ("base"):
#   ab<N>        deep -ab N without a photon map (-lr and -lw follow -ab, as the plan sets)
#   ad<N>, aa<V> the plan's own method with one ambient option changed
#   pm<N>_bw<B>  a global photon map of N photons gathered with bandwidth B (-ab 1)
#   paper        the paper's rtrace options (accuracy.paper)
#   converged    the reference: the plan's method at accuracy.converged's quality (a photon
#                map of converged.photons, or deep -ab converged.ab) ...
#   deep         ... checked by an independent method, path tracing: deep -ab check.ab
#                without the ambient cache (-aa 0, -ad check.ad) or a photon map;
#                lighting_table fails when the two differ by more than check.agreement
# rtrace's own options are the plan's (plan.json).
CONV = dict(ACC["converged"])
CHECK = dict(ACC["check"])
CONV_SET = {k: CONV[k] for k in ("aa", "ad", "as", "ar") if k in CONV}
LIGHTING = {
    "base": {"method": "plan"},
    "converged": {"method": "photon_map", "photons": CONV["photons"],
                  "bandwidth": CONV["bandwidth"], "set": CONV_SET, "or_ambient": CONV["ab"]},
    "deep": {"method": "ambient", "ab": CHECK["ab"],
             "set": {"aa": 0, "ad": CHECK["ad"], "as": 0}},
}
LIGHTING_ROWS = []                  # (option, value, setting)
for _v in ACC["ab"]:
    LIGHTING[f"ab{_v}"] = {"method": "ambient", "ab": _v}
    LIGHTING_ROWS.append(("ab", _v, f"ab{_v}"))
for _opt in ("ad", "aa"):
    for _v in ACC[_opt]:
        LIGHTING[f"{_opt}{_v}"] = {"method": "plan", "set": {_opt: _v}}
        LIGHTING_ROWS.append((_opt, _v, f"{_opt}{_v}"))
for _n in ACC["photons"]:
    for _b in ACC["bandwidths"]:
        LIGHTING[f"pm{_n}_bw{_b}"] = {"method": "photon_map", "photons": _n, "bandwidth": _b}
        LIGHTING_ROWS.append(("photons", f"{_n}/{_b}", f"pm{_n}_bw{_b}"))
if ACC["paper"]:
    LIGHTING["paper"] = {"method": "plan", "set": {**ACC["paper"], "ap": None}}
    LIGHTING_ROWS.append(("paper", "", "paper"))


rule lighting_point:
    input:
        plan=PLAN,
        oct=f"{RES}/scene/calibrated.oct",
        points=POINTS,
    output:
        f"{RES}/lighting/{{setting}}.json",
    wildcard_constraints:
        setting="|".join(sorted(LIGHTING, key=len, reverse=True)).replace(".", r"\."),
    params:
        base=runconfig.rtrace_options(config["rtrace"]).split(),
        spec=lambda w_: LIGHTING[w_.setting],
        viewpoint=SCENE.viewpoint,
        samples=ACC["point_samples"],
        grid=ACC["grid"],
    log:
        f"{RES}/logs/lighting_{{setting}}.log",
    benchmark:
        f"{RES}/benchmarks/lighting_{{setting}}.tsv"
    threads: 1
    script:
        "../scripts/rule_lighting.py"


rule lighting_table:
    input:
        settings=expand(f"{RES}/lighting/{{s}}.json", s=sorted(LIGHTING)),
        points=POINTS,
    output:
        csv=report(f"{RES}/lighting.csv", caption="../report/lighting_csv.rst",
                   category="Lighting", labels={"table": "lighting accuracy and cost"}),
        png=report(f"{RES}/lighting.png", caption="../report/lighting_png.rst",
                   category="Lighting", labels={"figure": "lighting error vs CPU time"}),
    params:
        rows=LIGHTING_ROWS,
        settings=sorted(LIGHTING),
        agreement=CHECK["agreement"],
        benches={s: f"{RES}/benchmarks/lighting_{s}.tsv" for s in LIGHTING},
    log:
        f"{RES}/logs/lighting_table.log",
    script:
        "../scripts/rule_lighting_table.py"


rule lighting_noise:
    # the photon map's own noise in a picture (two photon maps, two seeds) beside E's
    # anti-aliasing error (scripts/rule_lighting_noise.py)
    input:
        oct=f"{RES}/scene/calibrated.oct",
        plan=PLAN,
        pmap=pmap_of("calibrated"),
        reference=f"{RES}/reference.hdr",
        e=f"{RES}/E.hdr",
    output:
        f"{RES}/lighting_noise.json",
    params:
        size=[RUN.width, RUN.height],
        rays=ray_command(RUN.width, RUN.height, 0, RUN.height, 0.0)[0],
        fmt=ray_command(RUN.width, RUN.height, 0, RUN.height, 0.0)[1],
        seed=ACC["noise"]["seed"],
        flat_fraction=ACC["noise"]["flat_fraction"],
    log:
        f"{RES}/logs/lighting_noise.log",
    benchmark:
        f"{RES}/benchmarks/lighting_noise.tsv"
    threads: 1
    script:
        "../scripts/rule_lighting_noise.py"
