# The headset viewer (issue 17): results/<scene>/viewer/, a static WebXR page that shows the
# over-under panorama in a headset (stage T by default, any of config run.viewer_stages), the simulated
# luminance under a reticle and in false colour. It only reads the stages and stage T's PNG
# (and, with lighting presets, the light groups' pictures, which it composes with a dimmer
# and a CCT control per group, and each preset's PNG and linear picture; with a sky sweep,
# the other skies' stage T and final stage, in the switcher).
# The page's libraries are npm packages pinned in viewer/package-lock.json: the script runs
# `npm ci` in viewer/ the first time (as the Makefile does), so it runs where snakemake
# runs (the registry may be out of a cluster node's reach). Serve it: bin/serve, make view.


def viewer_lighting():
    """The light groups' pictures and the presets the page composes (radpano/viewer.py
    lighting_manifest), the paths as strings; None without presets."""
    if not PRESETS:
        return None
    groups = {g.name: g for g in LIGHT.groups}

    def unit(g):                   # a group of mixed colours: dimmed only, its factor grey
        return list(g.nominal_rgb) if g.nominal_rgb else [1.0, 1.0, 1.0]

    return {
        "stage": PRESET_FINAL,
        "groups": [{"name": g.name, "picture": f"{RES}/groups/{g.name}/{PRESET_FINAL}.hdr",
                    "nominal_rgb": unit(g), "nominal_cct_k": g.nominal_cct_k,
                    "recolourable": g.recolourable} for g in LIGHT.groups],
        "presets": [{"name": p, "groups": {n: {"dim": s.dim,
                                               "rgb": list(s.rgb) if s.rgb else unit(groups[n]),
                                               "cct_k": s.cct_k}
                                           for n, s in LIGHT.presets[p].items()},
                     "device_png": f"{RES}/presets/{p}/{PRESET_FINAL}_{RUN.device}.png",
                     "linear": f"{RES}/presets/{p}/{PRESET_FINAL}.hdr"} for p in PRESETS],
        "reference_preset": LIGHT.reference,
    }


VIEWER_LIGHTING = viewer_lighting()
# a sky sweep's other skies: each one's stage T and final stage, in the switcher
VIEWER_SKIES = [{"name": n, "device_png": f"{SKY_RES[n]}/{FINAL}_{RUN.device}.png",
                 "linear": f"{SKY_RES[n]}/{FINAL}.hdr"} for n in SKIES]


rule viewer_page:
    input:
        stages=expand(f"{RES}/{{stage}}.hdr", stage=VIEWER_STAGES),
        device_png=f"{RES}/{FINAL}_{RUN.device}.png",
        page=[str(BASE / "viewer" / f) for f in
              ("index.html", "viewer.js", "package.json", "package-lock.json")],
        # the light groups' pictures and the presets' (with presets only)
        lighting=([g["picture"] for g in VIEWER_LIGHTING["groups"]] +
                  [f for p in VIEWER_LIGHTING["presets"] for f in (p["device_png"], p["linear"])]
                  if VIEWER_LIGHTING else []),
        skies=[f for sk in VIEWER_SKIES for f in (sk["device_png"], sk["linear"])],
        # the glare by gaze direction the page reads out (rules/glare.smk, glare.enabled)
        **({"glare": f"{RES}/glare.json"} if GLARE_DEFAULT else {}),
    output:
        directory(VIEWER_DIR),
    params:
        stages=VIEWER_STAGES,
        source_stage=FINAL,        # stage T is it tone-mapped (rules/tonemap.smk)
        gamma=RUN.device_profile["gamma"],
        title=f"{SCENE.name} · {RUN.device_profile['name']}",
        forward=RUN.azimuth,       # the scene azimuth the centre column faces
        lighting=VIEWER_LIGHTING,
        skies=VIEWER_SKIES,
        sky=SKY.name if SKY else None,
    localrule: True                # bookkeeping: where snakemake runs
    log:
        f"{RES}/logs/viewer.log",
    script:
        "../scripts/rule_viewer.py"
