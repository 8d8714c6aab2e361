"""make radiance (radpano/radbuild.py): where the source comes from, how it is checked,
the stamp, and the build it left (when one was made)."""
from __future__ import annotations

import json
import os
import subprocess
import tarfile
from pathlib import Path

import pytest

from conftest import ROOT, radiance_or_skip
from radpano import radbuild, radenv


def tree(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        p = root / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return root


def tarball(path: Path, src: Path, top: str) -> Path:
    with tarfile.open(path, "w:gz") as tf:
        tf.add(src, arcname=top)
    return path


def test_tree_digest_leaves_out_doc_and_test_and_sees_every_other_byte(tmp_path):
    a = tree(tmp_path / "a", {"src/rt/x.c": "int x;\n", "README": "r\n"})
    b = tree(tmp_path / "b", {"README": "r\n", "src/rt/x.c": "int x;\n",
                              "doc/man.1": "big\n", "test/data": "big\n"})
    assert radbuild.tree_digest(a) == radbuild.tree_digest(b)
    assert radbuild.tree_digest(a, ()) != radbuild.tree_digest(b, ())
    (b / "src" / "rt" / "x.c").write_text("int y;\n")
    assert radbuild.tree_digest(a) != radbuild.tree_digest(b)
    (b / "src" / "rt" / "x.c").write_text("int x;\n")
    (b / "src" / "rt" / "x.c").rename(b / "src" / "rt" / "y.c")   # a name is content too
    assert radbuild.tree_digest(a) != radbuild.tree_digest(b)


def test_a_named_directory_is_used_as_it_is(tmp_path):
    src = tree(tmp_path / "mine", {"CMakeLists.txt": "x\n"})
    s = radbuild.radiance_source({"RADIANCE_SRC": str(src)}, tmp_path / "work")
    assert s.tree == src and not s.checked and s.archive_sha256 == ""
    assert s.digest == radbuild.tree_digest(src)


def test_a_named_tarball_is_unpacked_and_its_checksum_kept(tmp_path):
    src = tree(tmp_path / "t", {"CMakeLists.txt": "x\n", "src/a.c": "a\n"})
    tgz = tarball(tmp_path / "r.tar.gz", src, "radiance-9.9")
    s = radbuild.radiance_source({"RADIANCE_SRC": str(tgz)}, tmp_path / "work")
    assert s.tree.name == "radiance-9.9" and (s.tree / "src" / "a.c").read_text() == "a\n"
    assert s.archive_sha256 == radbuild.file_sha256(tgz) and not s.checked


def test_the_default_source_must_be_the_pinned_one(tmp_path):
    """The archive found in the work folder (fetched before, or put there for a machine
    without internet) is checked as a download is."""
    src = tree(tmp_path / "t", {"CMakeLists.txt": "not rad6R0P2\n"})
    (tmp_path / "work").mkdir()
    tgz = tarball(tmp_path / "work" / radbuild.ARCHIVE, src, "radiance-6.0P2")
    with pytest.raises(radbuild.BuildError) as e:
        radbuild.radiance_source({}, tmp_path / "work")
    msg = str(e.value)
    assert radbuild.RADIANCE_DIGEST in msg and str(tgz) in msg and "RADIANCE_SRC" in msg


def test_no_source_reachable_is_its_own_error(tmp_path, monkeypatch):
    def offline(url, dest, timeout=60):
        raise radbuild.SourceUnavailable(f"{url}: could not be fetched (offline)")
    monkeypatch.setattr(radbuild, "download", offline)
    with pytest.raises(radbuild.SourceUnavailable, match="github.com"):
        radbuild.radiance_source({}, tmp_path / "work")


def test_not_a_source_is_refused_by_name(tmp_path):
    bad = tmp_path / "nothing.tar.gz"
    bad.write_text("not a tarball")
    with pytest.raises(radbuild.BuildError, match="nothing.tar.gz: not a readable tarball"):
        radbuild.radiance_source({"RADIANCE_SRC": str(bad)}, tmp_path / "w")
    with pytest.raises(radbuild.BuildError, match="neither a directory nor a tarball"):
        radbuild.radiance_source({"RADIANCE_SRC": str(tmp_path / "gone")}, tmp_path / "w")
    two = tree(tmp_path / "two", {"a/x": "1", "b/y": "2"})
    with tarfile.open(tmp_path / "two.tar", "w") as tf:
        tf.add(two / "a", arcname="a")
        tf.add(two / "b", arcname="b")
    with pytest.raises(radbuild.BuildError, match="one top-level folder, found 2"):
        radbuild.unpack(tmp_path / "two.tar", tmp_path / "u")


def test_debian_suite_from_either_sources_format(tmp_path):
    d = tmp_path / "apt"
    (d / "sources.list.d").mkdir(parents=True)
    (d / "sources.list.d" / "debian.sources").write_text(
        "Types: deb\nURIs: http://deb.debian.org/debian\nSuites: bookworm bookworm-updates\n"
        "Components: main\n\nTypes: deb\nURIs: http://deb.debian.org/debian-security\n"
        "Suites: bookworm-security\nComponents: main\n")
    assert radbuild.debian_suite(d) == ("http://deb.debian.org/debian", "bookworm")
    (d / "sources.list.d" / "debian.sources").unlink()
    (d / "sources.list").write_text(
        "# comment\ndeb http://security.debian.org/ trixie-security main\n"
        "deb [arch=amd64] http://ftp.example.org/debian trixie main contrib\n")
    assert radbuild.debian_suite(d) == ("http://ftp.example.org/debian", "trixie")
    (d / "sources.list").write_text("")
    assert radbuild.debian_suite(d) is None


def test_if_available_says_so_and_succeeds_only_when_no_source_is_reachable(
        tmp_path, monkeypatch, capsys):
    def offline(env, work=None):
        raise radbuild.SourceUnavailable("nowhere")
    monkeypatch.setattr(radbuild, "radiance_source", offline)
    assert radbuild.main(["--if-available"]) == 0
    assert "not built — no source reachable: nowhere" in capsys.readouterr().err
    assert radbuild.main([]) == 1

    def broken(env, work=None):
        raise radbuild.BuildError("radiance build: `make` failed with exit 2")
    monkeypatch.setattr(radbuild, "radiance_source", broken)
    assert radbuild.main(["--if-available"]) == 1   # a failed build is never excused
    assert "failed with exit 2" in capsys.readouterr().err


def test_radiance_source_not_built_is_one_clear_message(tmp_path):
    with pytest.raises(radenv.RadianceNotFound, match="make radiance"):
        radenv.source_dirs(tmp_path / "nothing")


@pytest.fixture(scope="module")
def built() -> dict:
    """make radiance's stamp (radiance_or_skip: a skip when nothing was built)."""
    radiance_or_skip("source")       # radenv.source_dirs needs the stamp
    return radbuild.read_stamp()


def test_the_build_has_every_program_and_answers_its_version(built):
    for p in radbuild.PROGRAMS:
        assert (radbuild.PREFIX / "bin" / p).is_file(), p
    env = radenv.radiance_env("source")
    assert radenv.check_radiance(env) == built["version"]
    if built["source_checked"]:
        assert built["version"] == \
            f"RADIANCE 6.0.2 2026-02-01 LBNL (6.0.{radbuild.TAG_COMMIT})"
        assert built["radiance_digest"] == radbuild.RADIANCE_DIGEST


def test_normtiff_links_a_static_libtiff(built):
    """No libtiff.so among normtiff's libraries: the system's libtiff is not used."""
    out = subprocess.run(["ldd", str(radbuild.PREFIX / "bin" / "normtiff")],
                         capture_output=True, text=True).stdout
    assert "libtiff" not in out and "libc.so" in out


def test_a_second_build_is_up_to_date(built, capsys):
    key = radbuild.stamp_key(radbuild.radiance_source(dict(os.environ)), radbuild.PROGRAMS)
    assert {k: built.get(k) for k in key} == key, \
        "build/radiance is older than its source or radbuild.py: run make radiance"
    before = (radbuild.PREFIX / "bin" / "rtrace").stat().st_mtime_ns
    stamp = radbuild.build(dict(os.environ), Path(os.sys.executable))
    assert "up to date" in capsys.readouterr().out
    assert stamp == built and (radbuild.PREFIX / "bin" / "rtrace").stat().st_mtime_ns == before
    assert json.loads((radbuild.PREFIX / "build.json").read_text()) == built


def test_the_stamp_follows_the_source_and_the_program_list(built):
    src = radbuild.Source(Path("."), "x", built["radiance_digest"], "", True)
    assert radbuild.stamp_key(src, radbuild.PROGRAMS[:-1]) != \
        radbuild.stamp_key(src, radbuild.PROGRAMS)
    other = radbuild.Source(Path("."), "x", "0" * 64, "", False)
    assert radbuild.stamp_key(other, radbuild.PROGRAMS) != \
        radbuild.stamp_key(src, radbuild.PROGRAMS)
    assert ROOT / "build" / "radiance" == radbuild.PREFIX == radenv.SOURCE_PREFIX


def test_no_cmake_and_no_pip_is_one_clear_error(tmp_path, monkeypatch):
    fake = tmp_path / "python"
    fake.write_text("#!/bin/sh\necho 'no network' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setattr(radbuild.shutil, "which", lambda name: None)
    with pytest.raises(radbuild.BuildError, match=r"cmake: none .* failed \(1\): no network"):
        radbuild.find_cmake(fake)


@pytest.mark.parametrize("name,kind,link", [
    ("top/../../evil", tarfile.REGTYPE, ""), ("/abs/evil", tarfile.REGTYPE, ""),
    ("top/l", tarfile.SYMTYPE, "../../etc/passwd"), ("top/l", tarfile.SYMTYPE, "/etc"),
    ("top/dev", tarfile.CHRTYPE, ""),
])
def test_unsafe_members_are_refused(tmp_path, name, kind, link):
    """The checks for Pythons whose tarfile has no "data" filter (Debian 12's 3.11.2)."""
    m = tarfile.TarInfo(name)
    m.type, m.linkname = kind, link
    with pytest.raises(radbuild.BuildError, match="unsafe member"):
        radbuild._safe_member(m, tmp_path / "x.tar")
    ok = tarfile.TarInfo("top/sub/l")
    ok.type, ok.linkname = tarfile.SYMTYPE, "../file"
    radbuild._safe_member(ok, tmp_path / "x.tar")


def test_unpack_without_the_data_filter(tmp_path, monkeypatch):
    monkeypatch.delattr(tarfile, "data_filter", raising=False)
    src = tree(tmp_path / "t", {"src/a.c": "a\n"})
    (src / "src" / "l").symlink_to("a.c")
    top = radbuild.unpack(tarball(tmp_path / "r.tgz", src, "r-1"), tmp_path / "u")
    assert (top / "src" / "l").read_text() == "a\n"
