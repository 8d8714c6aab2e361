"""The overture in processes side by side: its rows split (raycmd.overture_parts)
and their ambient files merged (radpano/ambfile.py) into one cache rtrace reads whole."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from radpano import ambfile
from radpano.raycmd import overture_parts

from conftest import run

BOX = """void plastic grey 0 0 5 .5 .5 .5 0 0
void light lamp 0 0 3 50 50 50
lamp sphere bulb 0 0 4 0 0 1.6 .1
!genbox grey room 4 3 2 -i | xform -t -2 -1.5 -0.2
"""
OPTS = ["-ab", "1", "-ad", "64", "-as", "0", "-aa", "0.2", "-ar", "32"]


@given(height=st.integers(1, 400).map(lambda h: 2 * h), parts=st.integers(1, 9),
       bands=st.integers(1, 6))
@settings(max_examples=200, deadline=None)
def test_the_parts_trace_every_row_once_with_the_same_bands_of_both_eyes(height, parts, bands):
    split = overture_parts(height, parts, bands)
    eye = height // 2
    assert len(split) == min(parts, eye)
    rows = sorted(y for part in split for y0, y1 in part for y in range(y0, y1))
    assert rows == list(range(height))
    for part in split:
        assert part, "a part without rows"
        top = [(y0, y1) for y0, y1 in part if y1 <= eye]
        bottom = [(y0 - eye, y1 - eye) for y0, y1 in part if y0 >= eye]
        assert top == bottom and len(top) + len(bottom) == len(part)


def test_the_parts_of_the_default_overture_at_the_headset_size():
    """Two processes, eight bands an eye each of 360 rows, alternating."""
    split = overture_parts(5760, 2)
    assert [len(p) for p in split] == [8, 8]
    assert split[0][:2] == [(0, 360), (720, 1080)] and split[1][0] == (360, 720)
    assert split[0][4] == (2880, 3240)


def _rays(seed: int, n: int = 40) -> str:
    """The first n of a seed's 40 rays out of the box's centre, as rtrace reads them."""
    d = np.random.default_rng(seed).normal(size=(40, 3))[:n]
    return "".join(f"0 0 1 {x} {y} {z}\n" for x, y, z in d)


def _trace(amb: Path, rays: str, box: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    """rtrace of the rays in the box with the ambient file amb (it adds what it makes)."""
    return subprocess.run(["rtrace", "-h", "-ov", *OPTS, "-af", str(amb), str(box / "box.oct")],
                          input=rays, env=env, capture_output=True, text=True, check=True)


def _cache(tmp: Path, name: str, seed: int, env: dict[str, str]) -> Path:
    """An ambient file rtrace filled from a seed's rays out of the box's centre."""
    _trace(tmp / name, _rays(seed), tmp, env)
    return tmp / name


def _values(path: Path, env: dict[str, str]) -> list[str]:
    """The values lookamb reads from an ambient file, one text block each."""
    out = run(["lookamb", "-h", str(path)], env=env, text=True).stdout
    return [b for b in out.split("\n\n") if b.strip()]


@pytest.fixture(scope="module")
def box(tmp_path_factory, rad_env) -> Path:
    tmp = tmp_path_factory.mktemp("amb")
    (tmp / "box.rad").write_text(BOX)
    with open(tmp / "box.oct", "wb") as f:
        subprocess.run(["oconv", str(tmp / "box.rad")], stdout=f, cwd=tmp, env=rad_env,
                       check=True)
    return tmp


def test_the_merged_file_holds_every_parts_values_in_order(box, rad_env):
    a, b = _cache(box, "a.amb", 1, rad_env), _cache(box, "b.amb", 2, rad_env)
    va, vb = _values(a, rad_env), _values(b, rad_env)
    assert len(va) > 5 and len(vb) > 5
    merged = box / "m.amb"
    ambfile.merge(merged, [a, b])
    assert _values(merged, rad_env) == va + vb
    assert merged.read_bytes().startswith(ambfile.split(a)[0])


def test_rtrace_takes_the_merged_cache_as_its_own(box, rad_env):
    """Traced again with the merged file, rtrace finds the values both parts made: rays
    one part traced add nothing to it, and give within 1 % what they gave from that part's
    file alone (interpolated from the other part's neighbouring values too)."""
    a, b = _cache(box, "a2.amb", 3, rad_env), _cache(box, "b2.amb", 4, rad_env)
    merged = box / "m2.amb"
    ambfile.merge(merged, [a, b])
    size = merged.stat().st_size
    text = _rays(4, 5)                         # five of the rays b's file was made from
    p = _trace(merged, text, box, rad_env)
    assert "error" not in p.stderr.lower() and "warning" not in p.stderr.lower()
    assert merged.stat().st_size == size, "rtrace had to add values the merged file holds"
    again = box / "b2again.amb"
    again.write_bytes(b.read_bytes())
    q = _trace(again, text, box, rad_env)
    assert np.allclose(np.array(p.stdout.split(), float), np.array(q.stdout.split(), float),
                       rtol=0.01)


def _fake(path: Path, command: bytes = b"rtrace -ab 1 x.oct", body: bytes = b"\x01\x02") -> Path:
    path.write_bytes(b"#?RADIANCE\n" + command + b"\nFORMAT=Radiance_ambval\n\n"
                     + ambfile.MAGIC + body)
    return path


@pytest.mark.parametrize("bad, message", [
    (b"P6\n1 1\n255\n\x00\x00\x00", "does not start with"),
    (b"#?RADIANCE\nrtrace x.oct\nFORMAT=Radiance_ambval\n", "no ending empty line"),
    (b"#?RADIANCE\nrtrace x.oct\nFORMAT=32-bit_rle_rgbe\n\n\x02\x31", "FORMAT=Radiance_ambval"),
    (b"#?RADIANCE\nrtrace x.oct\nFORMAT=Radiance_ambval\n\n\x02\x30", "magic number 561"),
])
def test_a_part_that_is_not_an_ambient_file_is_named_and_nothing_is_written(tmp_path, bad,
                                                                            message):
    good = _fake(tmp_path / "good.amb")
    broken = tmp_path / "broken.amb"
    broken.write_bytes(bad)
    out = tmp_path / "out.amb"
    with pytest.raises(ValueError, match=message) as e:
        ambfile.merge(out, [good, broken])
    assert str(broken) in str(e.value)
    assert not out.exists() and not list(tmp_path.glob("*.merging"))


def test_parts_made_with_other_options_are_refused(tmp_path):
    a = _fake(tmp_path / "a.amb")
    b = _fake(tmp_path / "b.amb", command=b"rtrace -ab 2 x.oct")
    with pytest.raises(ValueError, match="-ab 2") as e:
        ambfile.merge(tmp_path / "out.amb", [a, b])
    assert str(b) in str(e.value) and not (tmp_path / "out.amb").exists()


def test_the_command_line_exits_non_zero_naming_a_missing_part(tmp_path, capsys):
    a = _fake(tmp_path / "a.amb")
    assert ambfile.main([str(tmp_path / "out.amb"), str(a), str(tmp_path / "gone.amb")]) == 1
    assert "gone.amb is missing" in capsys.readouterr().err
    assert not (tmp_path / "out.amb").exists()


def test_the_merged_header_is_dated_at_source_date_epoch(box, rad_env, monkeypatch):
    """rtrace dates an ambient file from its clock; the merged file is dated at
    SOURCE_DATE_EPOCH (as hdrstack dates the pictures), its records untouched, so two
    clean runs of the workflow give the same overture.amb."""
    a = _cache(box, "d.amb", 5, rad_env)
    head, records = ambfile.split(a)
    assert b"\nCAPDATE= " in head and b"\nGMT= " in head       # rtrace's own dates
    out = box / "dated.amb"
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1767225600")     # 2026-01-01 00:00:00 UTC
    assert ambfile.main([str(out), str(a)]) == 0
    h, r = ambfile.split(out)
    assert b"\nCAPDATE= 2026:01:01 00:00:00\nGMT= 2026:01:01 00:00:00\n" in h, h
    assert r == records and h.replace(b"2026:01:01 00:00:00", b"") == \
        re.sub(rb"(CAPDATE|GMT)= [^\n]*", rb"\1= ", head)
    assert _values(out, rad_env) == _values(a, rad_env)


def test_a_source_date_epoch_that_is_not_a_number_is_named(tmp_path, monkeypatch, capsys):
    a = _fake(tmp_path / "a.amb")
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
    assert ambfile.main([str(tmp_path / "out.amb"), str(a)]) == 2
    assert "SOURCE_DATE_EPOCH='yesterday'" in capsys.readouterr().err
    assert not (tmp_path / "out.amb").exists()
