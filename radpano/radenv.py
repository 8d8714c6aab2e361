"""Find Radiance and build the environment every rule and test runs it in.

Radiance comes from the pinned `pyradiance` wheel (its bin/ and lib/), from the build of
`make radiance` (build/radiance/, radpano.radbuild) when the config says `radiance:
source`, or from the user's PATH when it says `radiance: system`. RAYPATH is "." and the
project's own cal/ first, the scene's folder, Radiance's lib/, then the user's own RAYPATH
(a complete Radiance library where the wheel's lacks a file): `raypath`.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from collections.abc import Mapping
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CAL_DIR = ROOT / "cal"
SOURCE_PREFIX = ROOT / "build" / "radiance"   # make radiance's install (radbuild.PREFIX)
SOURCES = ("auto", "pyradiance", "source", "system")


class RadianceNotFound(RuntimeError):
    """Radiance could not be found or does not answer `rtrace -version`."""


def pyradiance_dirs() -> tuple[Path, Path]:
    """bin/ and lib/ of the installed pyradiance wheel."""
    try:
        import pyradiance  # noqa: PLC0415 (imported only when Radiance is wanted)
    except ImportError as exc:  # pragma: no cover - the venv always has it
        raise RadianceNotFound(
            "radiance: pyradiance is not installed in this Python "
            f"({exc}); run `make run` or `make test`, which set up .venv/"
        ) from exc
    base = Path(pyradiance.__file__).resolve().parent
    return base / "bin", base / "lib"


def source_dirs(prefix: Path = SOURCE_PREFIX) -> tuple[Path, Path]:
    """bin/ and lib/ of the Radiance `make radiance` built; RadianceNotFound if none."""
    if not (prefix / "bin" / "rtrace").is_file() or not (prefix / "build.json").is_file():
        raise RadianceNotFound(
            f"radiance: config says `radiance: source` but {prefix} holds no built "
            "Radiance; run `make radiance` (RADIANCE_SRC=<directory or tarball> for "
            "another source than the pinned rad6R0P2)")
    return prefix / "bin", prefix / "lib"


def chosen_source(prefix: Path = SOURCE_PREFIX) -> str:
    """What `radiance: auto` runs: "source" when make radiance built one at `prefix`,
    else "pyradiance"."""
    try:
        source_dirs(prefix)
    except RadianceNotFound:
        return "pyradiance"
    return "source"


def source_build(prefix: Path = SOURCE_PREFIX) -> dict[str, object] | None:
    """What `make radiance` recorded of its build (build.json), or None."""
    try:
        return json.loads((prefix / "build.json").read_text())
    except (OSError, ValueError):
        return None


def radiance_env(source: str = "pyradiance", base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment with Radiance's bin/ on PATH and cal/ + Radiance's lib/ on RAYPATH.

    source: "auto" (the source build where `make radiance` made one, else the wheel),
    "pyradiance" (the wheel), "source" (make radiance's build/radiance/) or "system"
    (whatever `rtrace` is on PATH; its lib/ is taken from RAYPATH if set, else from
    ../lib/ray beside the binary).
    """
    env = dict(os.environ if base is None else base)
    if source == "auto":
        source = chosen_source()
    if source in ("pyradiance", "source"):
        bindir, libdir = pyradiance_dirs() if source == "pyradiance" else source_dirs()
        env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"
    elif source == "system":
        rtrace = shutil.which("rtrace", path=env.get("PATH"))
        if rtrace is None:
            raise RadianceNotFound(
                "radiance: config says `radiance: system` but no rtrace is on PATH; "
                "put your Radiance bin/ on PATH or set `radiance: pyradiance`"
            )
        bindir = Path(rtrace).resolve().parent
        libdir = bindir.parent / "lib" / "ray"
    else:
        raise RadianceNotFound(f"radiance: unknown source '{source}' ({' | '.join(SOURCES)})")
    env["RAYPATH"] = raypath([str(CAL_DIR), str(libdir)], env.get("RAYPATH", ""))
    return env


def raypath(ours: list[str], user: str) -> str:
    """RAYPATH: "." (the working directory), `ours` (the project's cal/, Radiance's lib/),
    then the user's own RAYPATH (a complete Radiance library, say), each folder once; a
    user RAYPATH that already holds ours (a job the workflow started) keeps its order."""
    mine = {".", *ours}
    rest = [p for p in user.split(os.pathsep) if p and p not in mine]
    return os.pathsep.join(dict.fromkeys([".", *ours, *rest]))


def check_radiance(env: dict[str, str]) -> str:
    """The version line of `rtrace -version`, or RadianceNotFound with one clear message."""
    try:
        out = subprocess.run(
            ["rtrace", "-version"], env=env, capture_output=True, text=True, timeout=30
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise RadianceNotFound(f"radiance: `rtrace -version` did not run: {exc}") from exc
    line = out.stdout.strip() or out.stderr.strip()
    if out.returncode != 0 or not line.startswith("RADIANCE"):
        raise RadianceNotFound(
            f"radiance: `rtrace -version` did not answer (exit {out.returncode}): {line[:200]}"
        )
    return line


def source_date_epoch(base: Path, env: Mapping[str, str]) -> str:
    """The time the pictures' dates are set to (CAPDATE=, GMT=; hdrstack): the caller's
    SOURCE_DATE_EPOCH when set, else the last commit time of the checkout at `base`, else
    the Snakefile's modification time — so two clean runs give the same bytes anywhere."""
    given = env.get("SOURCE_DATE_EPOCH", "")
    if given:
        return given
    git = subprocess.run(["git", "-C", str(base), "log", "-1", "--format=%ct"],
                         capture_output=True, text=True)
    commit = git.stdout.strip()
    return commit if commit.isdigit() else str(int((base / "Snakefile").stat().st_mtime))


def workflow_env(env: Mapping[str, str], base: Path, python_bin: Path,
                 radiance: str) -> dict[str, str]:
    """The environment the workflow's rules run in: SOURCE_DATE_EPOCH fixed, this Python's
    bin/ (the venv's oiiotool, snakemake) first on PATH, activated or not, and Radiance
    from `radiance` (radiance_env). Raises RadianceNotFound."""
    out = dict(env)
    out["SOURCE_DATE_EPOCH"] = source_date_epoch(base, env)
    out["PATH"] = os.pathsep.join([str(python_bin), out.get("PATH", "")])
    return radiance_env(radiance, out)


def with_scene_dir(env: Mapping[str, str], scene_dir: str) -> dict[str, str]:
    """env with the scene's own folder on RAYPATH after "." and the project's cal/, before
    Radiance's lib/ and the user's RAYPATH: rad runs from the model's folder, so a model's
    own cal and data files come before the library's."""
    out = dict(env)
    parts = [p for p in out.get("RAYPATH", "").split(os.pathsep) if p and p != scene_dir]
    parts.insert(2 if parts[:2] == [".", str(CAL_DIR)] else 0, scene_dir)
    out["RAYPATH"] = os.pathsep.join(parts)
    return out


def radiance_error(stderr: str, limit: int = 2000) -> str:
    """What a Radiance program's stderr says went wrong, whole: its non-warning lines
    (`prog: fatal - ...`, `prog: system - ...`, any other text), the warnings only
    counted, so a fatal line never hides behind a screen of `warning -` lines."""
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    warnings = [ln for ln in lines if re.search(r":\s*warning\b", ln)]
    errors = [ln for ln in lines if ln not in warnings]
    text = "; ".join(errors) if errors else "; ".join(warnings[-3:])
    if len(text) > limit:
        text = text[:limit] + " ..."
    if errors and warnings:
        text += f" ({len(warnings)} warning(s) besides)"
    return text or "(nothing on stderr)"
