"""Rule script: validation.csv across the stages, and the one-lighting-solution check
(radpano/validation.py summarise, check_one_solution).

input: each stage's validation JSON; params: spread; output: validation.csv; log: the
table and the points whose stages disagree.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import validation  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    problems = validation.summarise(list(sm.input), sm.output[0], sm.params.spread)
    with open(sm.log[0], "w") as log:
        print(Path(sm.output[0]).read_text(), file=log)
        print("\n".join(problems) or "stages agree", file=log)
    validation.check_one_solution(problems)
