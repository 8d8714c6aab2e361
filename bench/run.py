"""Run every benchmark in bench/ (a module bench_*.py or a package bench_*/, each with a
main()) and print the figures; names on the command line (bench_x or x) pick some."""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))          # radpano

import common  # noqa: E402


def benchmarks() -> list[str]:
    """The benchmarks' module names, sorted."""
    return sorted(p.stem for p in HERE.glob("bench_*")
                  if p.suffix == ".py" or (p / "__init__.py").is_file())


def main() -> int:
    names = benchmarks()
    only = set(sys.argv[1:])
    unknown = only - set(names) - {n.removeprefix("bench_") for n in names}
    if unknown:
        print(f"no benchmark {' '.join(sorted(unknown))} (have: "
              f"{' '.join(n.removeprefix('bench_') for n in names)})", file=sys.stderr)
        return 2
    print(f"machine: {common.machine()}")
    for name in names:
        if only and name not in only and name.removeprefix("bench_") not in only:
            continue
        mod = importlib.import_module(name)
        print(f"== {name}")
        mod.main()
    if not names:
        print("no benchmarks yet")
    return 0


if __name__ == "__main__":
    sys.exit(main())
