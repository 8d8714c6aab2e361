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
The rest: pmap (photon maps), points and validation (reference points), metrics (image
error), costs (a job's CPU and benchmark files), hdrio (pictures), radenv (Radiance's
environment), workflow_config (config and scene files), cct (colour temperature), sphere
(the integrating sphere's closed form), snakemake_lock (a crashed run's lock).
"""
