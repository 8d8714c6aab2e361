"""radpano's Python library: what the rule scripts (scripts/rule_*.py), the commands
(bin/), the tests and the benchmarks share. Import it with the repository root on
sys.path (the Snakefile, the rule scripts, the commands, tests/conftest.py and bench/
put it there); nothing needs installing.

Its modules, one line each: docs/DESIGN.md, "The Python package".
"""
