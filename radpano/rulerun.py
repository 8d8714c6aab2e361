"""Running a rule script's work so that an expected failure is one message, not a traceback.

Contract: `run(work, what)` calls `work()`; an error radpano raises for bad input or a
failed Radiance program (the library's own exception classes, RuntimeError, ValueError,
OSError, a program's CalledProcessError) ends the job with `sys.exit("<what>: <message>")` (exit status 1, the message on
stderr, where Snakemake shows it beside the rule); any other exception is a bug and keeps
its traceback. Only rule scripts call it: the library itself never exits.
"""
from __future__ import annotations

import subprocess
import sys
from typing import Callable, TypeVar

T = TypeVar("T")

EXPECTED = (RuntimeError, ValueError, OSError, subprocess.CalledProcessError)


def run(work: Callable[[], T], what: str) -> T:
    """work(), or the job's end with one line naming `what` and the error."""
    try:
        return work()
    except subprocess.CalledProcessError as exc:
        cmd = exc.cmd if isinstance(exc.cmd, str) else " ".join(map(str, exc.cmd))
        sys.exit(f"{what}: `{cmd}` exited {exc.returncode} (its messages are in the rule's "
                 "log)")
    except EXPECTED as exc:
        sys.exit(f"{what}: {exc}")
