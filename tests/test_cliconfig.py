"""Settings from the command line, numbers as numbers (issue 28): Snakemake's --config
reads nested values with YAML's base loader (every scalar a string); radpano types them
as the schema asks before validating."""
from __future__ import annotations

import json

import pytest

from conftest import ROOT
from radpano import cliconfig
from wfutil import SNAKEMAKE

SCHEMA = json.loads((ROOT / "config" / "schema.json").read_text())


def test_strings_become_the_types_the_schema_asks_for():
    cfg = {"view": {"forward": "90", "ipd": "0.065", "ex": 0.0, "ez": 0.0, "name": "v1"},
           "validation": {"sample_flatness": "0.5"},
           "rtrace": {"ab": "2", "u": "false"},
           "tiles": "3", "scene": "office"}
    out = cliconfig.coerce(cfg, SCHEMA)
    assert out["view"] == {"forward": 90, "ipd": 0.065, "ex": 0.0, "ez": 0.0, "name": "v1"}
    assert out["validation"]["sample_flatness"] == 0.5
    assert out["tiles"] == 3 and out["scene"] == "office"
    assert out["view"]["forward"] == 90 and isinstance(out["view"]["forward"], int)
    # a vector, and null, where the schema allows them (oneOf)
    assert cliconfig.coerce({"view": {"forward": ["1", "0", "0"]}}, SCHEMA)["view"][
        "forward"] == [1, 0, 0]
    assert cliconfig.coerce({"view": {"forward": "null"}}, SCHEMA)["view"]["forward"] is None
    # what does not read as the type is left for the schema to name
    assert cliconfig.coerce({"view": {"ipd": "wide"}}, SCHEMA)["view"]["ipd"] == "wide"
    # a string where a string is allowed stays a string (a .rif view named "2")
    assert cliconfig.coerce({"view": {"name": "2"}}, SCHEMA)["view"]["name"] == "2"


@pytest.mark.workflow
def test_nested_settings_on_the_command_line(tmp_path):
    """`--config view='{forward: 90}' validation='{sample_flatness: 0.5}'` as the README
    writes it: the run starts (the other view keys kept), the rays turn by 90°."""
    import subprocess
    p = subprocess.run([SNAKEMAKE, "-n", "-p", "-s", str(ROOT / "Snakefile"), "-d",
                        str(tmp_path), "--cores", "2", "overture", "--config",
                        "view={forward: 90}", "validation={sample_flatness: 0.5}"],
                       capture_output=True, text=True)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out[-3000:]
    assert "-az 90 " in out and "-ipd 0.06 " in out
