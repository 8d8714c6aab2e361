"""The C tools' layout (tools/, docs/DESIGN.md "The C library"): the commands in
tools/cmd/, the library in folders by part, and no circle between files or parts
(bin/tools_graph.py: includes, and calls read from the objects of make tools)."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bin"))
import tools_graph  # noqa: E402

COMMANDS = {"eqrays", "gaussfilt", "devtone", "hdrstack", "rgbecat", "aamark", "aasplat", "pixadd",
            "eq2fish"}


def test_commands_are_the_files_of_cmd_and_have_the_mains():
    cmd = {p.stem for p in (ROOT / "tools" / "cmd").glob("*.c")}
    assert cmd == COMMANDS
    for p in (ROOT / "tools").glob("*/*.c"):
        has_main = "int main(" in p.read_text()
        assert has_main == (p.parent.name == "cmd"), p


def test_no_flat_files_and_unique_names():
    assert not list((ROOT / "tools").glob("*.[ch]")), "a .c or .h left at tools/'s top"
    names = [p.name for p in (ROOT / "tools").glob("*/*.[ch]")]
    assert len(names) == len(set(names)), "two files of one name (the archive keeps basenames)"


def test_include_graph_is_acyclic():
    g = tools_graph.include_graph()
    assert tools_graph.find_cycle(g) is None
    assert tools_graph.find_cycle({"a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]


def test_module_and_part_graphs_with_calls_are_acyclic():
    if not (tools_graph.OBJ / "cli" / "cli.o").exists():
        pytest.skip("no objects: make tools")
    mods = tools_graph.module_graph(calls=True)
    assert tools_graph.find_cycle(mods) is None
    parts = tools_graph.part_graph(mods)
    assert tools_graph.find_cycle(parts) is None
    assert "cmd" not in set().union(*parts.values()), "the library calls a command"


def test_script_exits_0():
    r = subprocess.run([sys.executable, str(ROOT / "bin" / "tools_graph.py"), "--no-calls"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "filter/filter_run -> " in r.stdout
