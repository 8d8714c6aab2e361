#!/usr/bin/env python3
"""The dependency graph of the C tools (tools/): which file includes which, and which
part of the library calls which; exits 1 when either has a circle.

  bin/tools_graph.py            the module graph, one "module -> modules" line each
  bin/tools_graph.py --files    the include graph of the files instead
  bin/tools_graph.py --parts    the graph of the parts (the folders: pic, filter, ...)
  bin/tools_graph.py --no-calls includes only (the calls need the objects of make tools)

A module is a .c file and its .h (pic/rgbe.c and pic/rgbe.h are pic/rgbe). Module A
depends on B when a file of A includes B's header, or, from the objects in build/obj/
(nm), when A's object uses a symbol B's object defines. The include graph of files must
be acyclic, and so must the module graph, and the graph of the parts (folders) it
implies: no two files, and no two parts, lean on each other.
"""
import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TOOLS = ROOT / "tools"
OBJ = ROOT / "build" / "obj"
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def sources():
    return sorted(p.relative_to(TOOLS).as_posix() for p in TOOLS.glob("*/*.[ch]"))


def include_graph():
    """file -> the files it includes (paths relative to tools/; includes name the part)."""
    files = set(sources())
    graph = {}
    for f in sorted(files):
        deps = set()
        for inc in INCLUDE.findall((TOOLS / f).read_text()):
            if inc not in files:
                raise SystemExit(f"tools/{f}: includes \"{inc}\", which is no file under tools/ "
                                 f"(includes name the part: \"pic/rgbe.h\")")
            deps.add(inc)
        graph[f] = deps
    return graph


def module(path):
    return path.rsplit(".", 1)[0]


def nm_symbols(obj):
    """(defined, undefined) external symbols of one object file."""
    out = subprocess.run(["nm", "-P", "-g", str(obj)], capture_output=True, text=True,
                         check=True).stdout
    defined, undefined = set(), set()
    for line in out.splitlines():
        parts = line.split()
        if len(parts) < 2:
            continue
        (undefined if parts[1] in "Uw" else defined).add(parts[0])
    return defined, undefined


def module_graph(calls=True):
    graph = {}
    for f, deps in include_graph().items():
        m = module(f)
        graph.setdefault(m, set()).update(module(d) for d in deps if module(d) != m)
    if calls:
        objs = {module(f): OBJ / (module(f) + ".o") for f in sources() if f.endswith(".c")}
        missing = [str(o) for o in objs.values() if not o.exists()]
        if missing:
            raise SystemExit(f"no objects to read the calls from ({missing[0]} …): run make tools "
                             f"first, or give --no-calls")
        syms = {m: nm_symbols(o) for m, o in objs.items()}
        owner = {s: m for m, (d, _) in syms.items() for s in d}
        for m, (_, undef) in syms.items():
            graph[m].update(owner[s] for s in undef if s in owner and owner[s] != m)
    return graph


def part_graph(mods):
    """folder -> the folders its modules depend on."""
    graph = {}
    for m, deps in mods.items():
        p = m.split("/")[0]
        graph.setdefault(p, set()).update(d.split("/")[0] for d in deps if d.split("/")[0] != p)
    return graph


def find_cycle(graph):
    """One circle as a list of nodes (first = last), or None."""
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in sorted(graph.get(n, ())):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state:
                c = visit(d)
                if c:
                    return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            c = visit(n)
            if c:
                return c
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", action="store_true", help="print the include graph of files")
    ap.add_argument("--parts", action="store_true", help="print the graph of the parts")
    ap.add_argument("--no-calls", action="store_true", help="modules from includes only")
    a = ap.parse_args(argv)
    files = include_graph()
    mods = module_graph(calls=not a.no_calls)
    parts = part_graph(mods)
    for n, deps in sorted((files if a.files else parts if a.parts else mods).items()):
        print(f"{n} -> {' '.join(sorted(deps)) if deps else '(nothing)'}")
    bad = 0
    for what, g in (("include", files), ("module", mods), ("part", parts)):
        c = find_cycle(g)
        if c:
            print(f"tools_graph: the {what} graph has a circle: {' -> '.join(c)}", file=sys.stderr)
            bad = 1
    return bad


if __name__ == "__main__":
    sys.exit(main())
