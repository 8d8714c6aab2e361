"""Rule script: validation.csv across the stages, and the one-lighting-solution check
(radpano/validation.py summarise, check_one_solution).

input: each stage's validation JSON; params: spread, flatness; output: validation.csv;
log: the table, the points whose stages disagree, the points left unchecked.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from radpano import validation  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    problems, notes = validation.summarise(list(sm.input), sm.output[0], sm.params.spread,
                                           sm.params.flatness)
    with open(sm.log[0], "w") as log:
        print(Path(sm.output[0]).read_text(), file=log)
        print("\n".join([*problems, *notes]) or "stages agree", file=log)
    try:
        validation.check_one_solution(problems)
    except validation.ValidationFailed as exc:
        Path(sm.output[0]).unlink(missing_ok=True)
        sys.exit(str(exc))
