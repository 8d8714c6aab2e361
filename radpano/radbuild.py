"""Build Radiance from its source tree into build/radiance/ (`make radiance`).

The source comes from RADIANCE_SRC (a directory or a tarball), else the rad6R0P2 archive
in build/radiance-work/ (ARCHIVE: fetched there from GitHub the first time, or put there
beforehand on a machine without internet, as .ci/run does with CI's copy). A source radpano
fetched or found there must have the known content
digest (tree_digest: every file outside doc/ and test/, so the GitHub archive, which
also holds those two, and the copy without them have the same digest); a source the
user names is built as it is and its digest recorded.

normtiff needs libtiff's LogLuv helpers (uv_encode, uv_decode), which libtiff exports
only when compiled with LOGLUV_PUBLIC=1: libtiff is built from source too, statically,
into build/libtiff/ (LIBTIFF_SRC, else Debian's source package of the machine's suite,
fetched by apt-get into private directories — the system's apt configuration and
libtiff are not touched — else the libtiff release archive).

A stamp (build/radiance/build.json) records what was built from what: nothing is rebuilt
when the sources, the program list and this file are unchanged.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PREFIX = ROOT / "build" / "radiance"
WORK = ROOT / "build" / "radiance-work"
LIBTIFF_PREFIX = ROOT / "build" / "libtiff"
STAMP_NAME = "build.json"

TAG = "rad6R0P2"
TAG_COMMIT = "c1700d56cc"   # its commit, as Radiance's version line names a git build
GITHUB_URL = f"https://github.com/LBNL-ETA/Radiance/archive/refs/tags/{TAG}.tar.gz"
ARCHIVE = f"Radiance-{TAG}.tar.gz"   # the pinned source's name in WORK, whoever put it there
# tree_digest of rad6R0P2 (LBNL-ETA/Radiance commit c1700d56, RADIANCE 6.0.2)
RADIANCE_DIGEST = "1d6315539746bc2733c6c46663d621dd1e880cee0e923cc3e755af855c0f9184"
LIBTIFF_ARCHIVE_URL = "https://download.osgeo.org/libtiff/tiff-4.5.0.tar.gz"
# tree_digest of libtiff 4.5.0 as Debian bookworm ships it (tiff_4.5.0.orig.tar.bz2, a
# release-tag export without a configure script: libtiff is built with CMake)
LIBTIFF_DIGEST = "a2649dc8d6263417441aeb748ceca3560895608be4be07d3fb05077a43ca7930"

# What the workflow, its tests and its benchmarks run, and what models' inline commands
# call (Radiance's generators, replmarks, obj2mesh, pkgBSDF; lookamb reads ambient
# files; evalglare the glare study's, vwrays its bench's direct fisheyes): nothing else
# is compiled.
PROGRAMS = (
    "rtrace", "oconv", "mkpmap", "rcalc", "cnt", "total", "pfilt", "pvalue", "pcomb",
    "getinfo", "normtiff", "ra_xyze", "xform", "genbox", "gensurf", "genrev", "genprism",
    "gensky", "gendaylit", "ies2rad", "mkillum", "getbbox", "genblinds", "genworm",
    "genclock", "replmarks", "obj2mesh", "pkgBSDF", "lookamb", "evalglare", "vwrays",
)


class BuildError(RuntimeError):
    """The build cannot go on; the message names what and where."""


class SourceUnavailable(BuildError):
    """No Radiance (or libtiff) source could be found or fetched."""


@dataclass(frozen=True)
class Source:
    """A source tree ready to build: where it is, what it came from, its digest."""

    tree: Path
    origin: str            # the directory, tarball or URL it came from
    digest: str            # tree_digest
    archive_sha256: str    # the tarball's SHA-256 ("" for a directory)
    checked: bool          # the digest was required to be the known one


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def tree_digest(root: Path, skip_top: tuple[str, ...] = ("doc", "test")) -> str:
    """SHA-256 over every regular file's relative path and content SHA-256, sorted, the
    top-level folders in skip_top left out; symbolic links count by their target text."""
    lines = []
    for dirpath, dirnames, filenames in os.walk(root):
        rel_dir = Path(dirpath).relative_to(root)
        if rel_dir == Path("."):
            dirnames[:] = [d for d in dirnames if d not in skip_top]
        for name in filenames:
            p = Path(dirpath) / name
            rel = (rel_dir / name).as_posix()
            if p.is_symlink():
                lines.append(f"{rel}\0link:{os.readlink(p)}")
            elif p.is_file():
                lines.append(f"{rel}\0{file_sha256(p)}")
    h = hashlib.sha256()
    for line in sorted(lines):
        h.update(line.encode("utf-8", "surrogateescape") + b"\n")
    return h.hexdigest()


def _safe_member(m: tarfile.TarInfo, archive: Path) -> None:
    """What tarfile's "data" filter refuses, for Pythons without it: absolute or
    upward paths, links leading out of the tree, devices."""
    parts = Path(m.name).parts
    bad = m.name.startswith("/") or ".." in parts or not (m.isfile() or m.isdir()
                                                         or m.issym() or m.islnk())
    if m.issym() or m.islnk():
        target = Path(m.linkname)
        base = Path(*parts[:-1]) if m.issym() else Path()
        bad |= target.is_absolute()
        depth = 0
        for part in (base / target).parts:
            depth += -1 if part == ".." else 1
            bad |= depth < 0
    if bad:
        raise BuildError(f"{archive}: unsafe member {m.name!r} (absolute, upward, a link "
                         "out of the tree or a device): not unpacked")


def unpack(archive: Path, dest: Path) -> Path:
    """Unpack a tarball with one top-level folder into dest (emptied first); that folder."""
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    try:
        with tarfile.open(archive) as tf:
            tops = {Path(m.name).parts[0] for m in tf.getmembers() if m.name.strip("./")}
            if len(tops) != 1:
                raise BuildError(f"{archive}: expected one top-level folder, found "
                                 f"{len(tops)} ({', '.join(sorted(tops)[:5])})")
            if hasattr(tarfile, "data_filter"):   # Python ≥ 3.11.4, 3.12
                tf.extractall(dest, filter="data")
            else:
                for m in tf.getmembers():
                    _safe_member(m, archive)
                tf.extractall(dest)
    except (tarfile.TarError, OSError) as exc:
        raise BuildError(f"{archive}: not a readable tarball ({exc})") from exc
    return dest / tops.pop()


def download(url: str, dest: Path, timeout: float = 60) -> None:
    """Fetch url into dest (written under a temporary name, renamed when complete)."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = dest.with_name(dest.name + ".part")
    try:
        with urllib.request.urlopen(url, timeout=timeout) as r, open(part, "wb") as f:
            shutil.copyfileobj(r, f)
    except (urllib.error.URLError, OSError, TimeoutError) as exc:
        part.unlink(missing_ok=True)
        raise SourceUnavailable(f"{url}: could not be fetched ({exc})") from exc
    part.replace(dest)


def _from_path(path: Path, work: Path, what: str) -> tuple[Path, str]:
    """A source tree from a directory (used in place) or a tarball (unpacked into
    work); and the tarball's SHA-256 ("" for a directory)."""
    if path.is_dir():
        return path, ""
    if path.is_file():
        return unpack(path, work / f"{what}-src"), file_sha256(path)
    raise BuildError(f"{what}: {path} is neither a directory nor a tarball")


def _checked(tree: Path, origin: str, sha: str, known: str, what: str) -> Source:
    digest = tree_digest(tree)
    if digest != known:
        raise BuildError(
            f"{what}: {origin} has tree digest {digest}, not the known {known}: "
            f"not the source radpano pins; name it in {what.upper()}_SRC to build it anyway")
    return Source(tree, origin, digest, sha, True)


def radiance_source(env: dict[str, str], work: Path = WORK) -> Source:
    """The Radiance source: RADIANCE_SRC, else the pinned archive in `work` (fetched from
    GitHub when it is not there yet), checked against the pinned digest."""
    given = env.get("RADIANCE_SRC", "")
    if given:
        path = Path(given).expanduser().resolve()
        tree, sha = _from_path(path, work, "radiance")
        return Source(tree, str(path), tree_digest(tree), sha, False)
    archive = work / ARCHIVE
    origin = str(archive)
    if not archive.is_file():
        download(GITHUB_URL, archive)
        origin = GITHUB_URL
    tree, sha = _from_path(archive, work, "radiance")
    return _checked(tree, origin, sha, RADIANCE_DIGEST, "radiance")


def debian_suite(sources_dir: Path = Path("/etc/apt")) -> tuple[str, str] | None:
    """(mirror URI, suite) of the machine's first Debian `deb` entry, from
    sources.list.d/*.sources (deb822) or sources.list; None when there is none."""
    for f in sorted((sources_dir / "sources.list.d").glob("*.sources")):
        for stanza in f.read_text(errors="replace").split("\n\n"):
            fields = dict(
                (k.strip().lower(), v.strip())
                for k, _, v in (line.partition(":") for line in stanza.splitlines()
                                if line and not line.startswith("#"))
            )
            if "deb" in fields.get("types", "").split() and "uris" in fields:
                suites = [s for s in fields.get("suites", "").split()
                          if not re.search(r"-(updates|security|backports)$", s)]
                if suites:
                    return fields["uris"].split()[0], suites[0]
    lst = sources_dir / "sources.list"
    if lst.is_file():
        for line in lst.read_text(errors="replace").splitlines():
            m = re.match(r"\s*deb\s+(?:\[[^]]*\]\s+)?(\S+)\s+(\S+)\s", line)
            if m and not re.search(r"-(updates|security|backports)$", m.group(2)):
                return m.group(1), m.group(2)
    return None


def fetch_debian_tiff(work: Path) -> Path:
    """Debian's upstream libtiff tarball (tiff_*.orig.tar.*) by `apt-get source
    --download-only`, with a private source list, lists and cache under work/apt."""
    if shutil.which("apt-get") is None:
        raise SourceUnavailable("libtiff: no apt-get on this machine")
    found = debian_suite()
    if found is None:
        raise SourceUnavailable("libtiff: no Debian `deb` line in /etc/apt")
    uri, suite = found
    apt = work / "apt"
    for d in ("parts", "lists/partial", "cache/archives/partial", "dl"):
        (apt / d).mkdir(parents=True, exist_ok=True)
    keyring = "/usr/share/keyrings/debian-archive-keyring.gpg"
    (apt / "parts" / "radpano-src.sources").write_text(
        f"Types: deb-src\nURIs: {uri}\nSuites: {suite}\nComponents: main\n"
        + (f"Signed-By: {keyring}\n" if Path(keyring).is_file() else ""))
    opts = ["-o", "Dir::Etc::SourceList=/dev/null", "-o", f"Dir::Etc::SourceParts={apt}/parts",
            "-o", f"Dir::State::Lists={apt}/lists", "-o", f"Dir::Cache={apt}/cache",
            "-o", "Debug::NoLocking=1", "-o", "APT::Sandbox::User=root", "-q"]
    for args in (["update"], ["source", "--download-only", "tiff"]):
        r = subprocess.run(["apt-get", *opts, *args], cwd=apt / "dl",
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise SourceUnavailable(f"libtiff: `apt-get {' '.join(args)}` failed "
                                    f"({r.returncode}): {r.stderr.strip()[-300:]}")
    origs = sorted((apt / "dl").glob("tiff_*.orig.tar.*"))
    if not origs:
        raise SourceUnavailable(f"libtiff: apt-get source gave no tiff_*.orig.tar.* in {apt}/dl")
    return origs[-1]


def libtiff_source(env: dict[str, str], work: Path = WORK) -> Source:
    """libtiff's source: LIBTIFF_SRC, else Debian's source package (authenticated by
    apt's signed indexes), else the release archive. Its digest is recorded, and
    `checked` says whether it is the one radpano was tested with (LIBTIFF_DIGEST)."""
    given = env.get("LIBTIFF_SRC", "")
    if given:
        path = Path(given).expanduser().resolve()
        tree, sha = _from_path(path, work, "libtiff")
        origin = str(path)
    else:
        try:
            archive = fetch_debian_tiff(work)
            origin = f"Debian source package {archive.name}"
        except SourceUnavailable as first:
            archive = work / Path(LIBTIFF_ARCHIVE_URL).name
            try:
                if not archive.is_file():
                    download(LIBTIFF_ARCHIVE_URL, archive)
            except SourceUnavailable as second:
                raise SourceUnavailable(f"{first}; {second}") from second
            origin = LIBTIFF_ARCHIVE_URL
        tree, sha = _from_path(archive, work, "libtiff")
    digest = tree_digest(tree, ())
    return Source(tree, origin, digest, sha, digest == LIBTIFF_DIGEST)


def run(cmd: list[str], cwd: Path, log: Path, what: str,
        env: dict[str, str] | None = None) -> None:
    """Run one build step, its output appended to log; a failure names the step, the
    exit status and the log's last lines."""
    with open(log, "a") as f:
        f.write(f"\n$ (cd {cwd} && {' '.join(cmd)})\n")
        f.flush()
        r = subprocess.run(cmd, cwd=cwd, stdout=f, stderr=subprocess.STDOUT, env=env)
    if r.returncode != 0:
        tail = "".join(log.read_text(errors="replace").splitlines(True)[-15:])
        raise BuildError(f"{what}: `{' '.join(cmd)}` failed with exit {r.returncode} "
                         f"(log {log}):\n{tail}")


def find_cmake(python: Path) -> str:
    """cmake ≥ 3.16 from PATH; otherwise the pinned one of requirements-build.txt,
    installed into this Python's environment."""
    for cand in (shutil.which("cmake"), str(python.parent / "cmake")):
        if cand and Path(cand).is_file():
            out = subprocess.run([cand, "--version"], capture_output=True, text=True).stdout
            m = re.search(r"version (\d+)\.(\d+)", out)
            if m and (3, 16) <= (int(m.group(1)), int(m.group(2))) < (4, 0):
                return cand
    req = ROOT / "requirements-build.txt"
    r = subprocess.run([str(python), "-m", "pip", "install", "--quiet",
                        "--disable-pip-version-check", "-r", str(req)],
                       capture_output=True, text=True)
    if r.returncode != 0 or not (python.parent / "cmake").is_file():
        raise BuildError(f"cmake: none 3.16–3.x on PATH, and `pip install -r {req}` failed "
                         f"({r.returncode}): {r.stderr.strip()[-300:]}")
    return str(python.parent / "cmake")


def build_libtiff(src: Source, cmake: str, prefix: Path, log: Path, jobs: int) -> None:
    """Static libtiff with the LogLuv helpers exported, no optional codecs (normtiff
    writes uncompressed or LZW), into prefix/{include,lib}."""
    if prefix.exists():
        shutil.rmtree(prefix)
    bdir = WORK / "libtiff-build"
    if bdir.exists():
        shutil.rmtree(bdir)
    off = ["zlib", "libdeflate", "pixarlog", "jpeg", "old-jpeg", "jbig", "lerc", "lzma",
           "zstd", "webp", "cxx", "tiff-tools", "tiff-tests", "tiff-contrib", "tiff-docs"]
    run([cmake, "-S", str(src.tree), "-B", str(bdir), "-DCMAKE_BUILD_TYPE=Release",
         "-DBUILD_SHARED_LIBS=OFF", "-DCMAKE_POSITION_INDEPENDENT_CODE=ON",
         "-DCMAKE_C_FLAGS=-DLOGLUV_PUBLIC=1", f"-DCMAKE_INSTALL_PREFIX={prefix}",
         "-DCMAKE_INSTALL_LIBDIR=lib", *(f"-D{o}=OFF" for o in off)],
        WORK, log, "libtiff configure")
    run([cmake, "--build", str(bdir), "-j", str(jobs), "--target", "tiff"], WORK, log,
        "libtiff build")
    run([cmake, "--install", str(bdir), "--component", "Unspecified"], WORK, log,
        "libtiff install")
    lib = prefix / "lib" / "libtiff.a"
    if not lib.is_file() or not (prefix / "include" / "tiffio.h").is_file():
        raise BuildError(f"libtiff: the install left no {lib} or tiffio.h")
    nm = subprocess.run(["nm", str(lib)], capture_output=True, text=True).stdout
    if not re.search(r" T uv_encode$", nm, re.M):
        raise BuildError(f"libtiff: {lib} does not export uv_encode (LOGLUV_PUBLIC)")


def build_radiance(src: Source, cmake: str, tiff: Path, prefix: Path, log: Path,
                   jobs: int, programs: tuple[str, ...]) -> None:
    """Configure Radiance headless (Release) against the static libtiff, build only
    `programs`, and copy them and the cal library into prefix/{bin,lib}."""
    tree = src.tree
    newest = max((p.lstat().st_mtime for p in tree.rglob("*") if p.is_file()), default=0)
    bdir = WORK / "radiance-build"
    if bdir.exists():
        shutil.rmtree(bdir)
    # CMakeLists.txt copies a test/ folder at configure time: the source tarball has none
    # (a source given as a directory is never written to: the build uses a copy of it)
    if not (tree / "test").is_dir():
        if tree.is_relative_to(WORK):
            (tree / "test").mkdir()
        else:
            copy = WORK / "radiance-src"
            if copy.exists():
                shutil.rmtree(copy)
            shutil.copytree(tree, copy, symlinks=True)
            (copy / "test").mkdir()
            tree = copy
    # The version line (rtrace -version) holds a commit and a date: the commit is the
    # pinned tag's (or the source's digest), never that of a git repository the build
    # folder happens to lie in, and the date the source's newest file's, so that two
    # builds of one source answer the same
    tweak = TAG_COMMIT if src.checked else f"src{src.digest[:10]}"
    benv = {**os.environ, "SOURCE_DATE_EPOCH": str(int(newest))}
    real_date = shutil.which("date")
    if real_date:  # Radiance's CMake asks `date +%F` for the version line's date
        shim = WORK / "shim"
        shim.mkdir(exist_ok=True)
        (shim / "date").write_text(
            f'#!/bin/sh\nexec {real_date} -u -d "@$SOURCE_DATE_EPOCH" "$@"\n')
        (shim / "date").chmod(0o755)
        benv["PATH"] = f"{shim}{os.pathsep}{benv.get('PATH', '')}"
    run([cmake, "-S", str(tree), "-B", str(bdir), "-DBUILD_HEADLESS=ON",
         "-DCMAKE_BUILD_TYPE=Release", "-DCMAKE_DISABLE_FIND_PACKAGE_Git=TRUE",
         f"-DPROJECT_VERSION_TWEAK={tweak}", f"-DTIFF_LIBRARY={tiff / 'lib' / 'libtiff.a'}",
         f"-DTIFF_INCLUDE_DIR={tiff / 'include'}"], WORK, log, "radiance configure", benv)
    run([cmake, "--build", str(bdir), "-j", str(jobs), "--target", *programs], WORK, log,
        "radiance build", benv)
    if prefix.exists():
        shutil.rmtree(prefix)
    (prefix / "bin").mkdir(parents=True)
    for p in programs:
        exe = bdir / "bin" / p
        if not exe.is_file():
            raise BuildError(f"radiance: {p} was not built (expected {exe})")
        shutil.copy2(exe, prefix / "bin" / p)
    shutil.copytree(bdir / "lib", prefix / "lib")
    if not (prefix / "lib" / "rayinit.cal").is_file():
        raise BuildError(f"radiance: no rayinit.cal in {bdir / 'lib'}: the cal library is missing")


def stamp_key(rad: Source, programs: tuple[str, ...]) -> dict[str, object]:
    """What the built Radiance depends on: a change to any of it rebuilds."""
    return {"radiance_digest": rad.digest, "programs": list(programs),
            "builder_sha256": file_sha256(Path(__file__))}


def read_stamp(prefix: Path = PREFIX) -> dict[str, object] | None:
    try:
        return json.loads((prefix / STAMP_NAME).read_text())
    except (OSError, ValueError):
        return None


def build(env: dict[str, str], python: Path, jobs: int = 2,
          programs: tuple[str, ...] = PROGRAMS, prefix: Path = PREFIX) -> dict[str, object]:
    """Build (or find up to date) Radiance into prefix; the stamp's content."""
    WORK.mkdir(parents=True, exist_ok=True)
    rad = radiance_source(env)
    key = stamp_key(rad, programs)
    old = read_stamp(prefix)
    if old is not None and {k: old.get(k) for k in key} == key \
            and all((prefix / "bin" / p).is_file() for p in programs):
        print(f"radiance: up to date in {prefix} ({old.get('version')})")
        return old
    log = WORK / "build.log"
    log.write_text("")
    tiff = libtiff_source(env)
    cmake = find_cmake(python)
    print(f"radiance: libtiff from {tiff.origin}", flush=True)
    build_libtiff(tiff, cmake, LIBTIFF_PREFIX, log, jobs)
    print(f"radiance: building {len(programs)} programs from {rad.origin}", flush=True)
    build_radiance(rad, cmake, LIBTIFF_PREFIX, prefix, log, jobs, programs)
    version = subprocess.run([str(prefix / "bin" / "rtrace"), "-version"],
                             capture_output=True, text=True,
                             env={**env, "RAYPATH": str(prefix / "lib")}).stdout.strip()
    if not version.startswith("RADIANCE"):
        raise BuildError(f"radiance: the built rtrace does not answer -version ({version!r})")
    stamp = {**key, "version": version, "source": rad.origin,
             "source_sha256": rad.archive_sha256, "source_checked": rad.checked,
             "libtiff_source": tiff.origin, "libtiff_digest": tiff.digest,
             "libtiff_sha256": tiff.archive_sha256, "libtiff_known": tiff.checked,
             "compiler": subprocess.run(["cc", "--version"], capture_output=True,
                                        text=True).stdout.splitlines()[:1]}
    tmp = prefix / (STAMP_NAME + ".part")
    tmp.write_text(json.dumps(stamp, indent=1) + "\n")
    tmp.replace(prefix / STAMP_NAME)
    print(f"radiance: built {version} into {prefix}")
    return stamp


def main(argv: list[str]) -> int:
    import argparse  # noqa: PLC0415
    ap = argparse.ArgumentParser(prog="build-radiance", description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--if-available", action="store_true",
                    help="no source reachable: say so and exit 0 (a failed build still fails)")
    a = ap.parse_args(argv)
    try:
        build(dict(os.environ), Path(sys.executable), a.jobs)
    except SourceUnavailable as exc:
        if a.if_available:
            print(f"radiance: not built — no source reachable: {exc}\n"
                  "radiance: the tests of the Radiance built from source will skip",
                  file=sys.stderr)
            return 0
        print(f"radiance: {exc}", file=sys.stderr)
        return 1
    except BuildError as exc:
        print(f"radiance: {exc}", file=sys.stderr)
        return 1
    return 0
