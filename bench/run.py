"""Run every benchmark in bench/ (files bench_*.py, each with a main()) and print the figures."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))          # radpano

import common  # noqa: E402


def main() -> int:
    print(f"machine: {common.machine()}")
    benches = sorted(HERE.glob("bench_*.py"))
    only = set(sys.argv[1:])
    for path in benches:
        if only and path.stem not in only and path.stem.removeprefix("bench_") not in only:
            continue
        spec = importlib.util.spec_from_file_location(path.stem, path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        print(f"== {path.stem}")
        mod.main()
    if not benches:
        print("no benchmarks yet")
    return 0


if __name__ == "__main__":
    sys.exit(main())
