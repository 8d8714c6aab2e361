"""radpano's Python library: what the rule scripts (scripts/rule_*.py), the commands
(bin/), the tests and the benchmarks share. Import it with the repository root on
sys.path (the Snakefile, the rule scripts, the commands, tests/conftest.py and bench/
put it there); nothing needs installing.

The planner, in the order the data flows:
  radscene    the Radiance scene reader (xform expansion, words, primitives)
  materials   the material model (reflectance, specularity, lights)
  geometry    surface shapes and how big a source looks
  enclosure   the scene measured as an enclosure (area, rho, volume, sources)
  policy      the rtrace options the analysis calls for, each with a reason
  plan        plan.json: built, written, shown as a table, read back as options
The stages and studies the rule scripts call:
  luminaire   ies2rad's luminaires placed in the scene
  calibration the luminaire's flux factor fitted to the reference points
  pmap        photon maps
  points, validation   the reference points traced and read from pictures; stage V
  metrics     image error; accuracy the accuracy study's tables; costs what a job and a
              picture cost
  lighting    the lighting study (settings, rays, errors, the convergence check);
              photon_noise the photon map's noise in a picture
  figures     the plots, the contact sheet and the previews
  exr         a picture as OpenEXR; provenance how the results were made
The workflow's set-up (rules/common.smk): runconfig (the Run the rules share), scene (a
scene read into a Scene), forward (the forward direction), device (a headset's profile
and sizes), raycmd (the ray commands, tiles and the overture's bands).
The rest: hdrio (pictures), radenv (Radiance's environment), cct (colour temperature),
sphere (the integrating sphere's closed form), snakemake_lock (a crashed run's lock).
"""
