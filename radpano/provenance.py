"""provenance.json: how a workflow's results were made — Radiance, the tools' hashes, the
project's commit, the compiler, the Radiance build's source and checksums (when
Radiance was built from source), Python and packages, the machine, the work directory,
SOURCE_DATE_EPOCH, the panorama size, the device and the config.

Contract: `provenance` gathers the facts as a JSON-ready dict (values json.dumps can
write with default=str); a fact it cannot learn (git outside a repository, no compiler)
reads "unknown".
"""
from __future__ import annotations

import datetime
import hashlib
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

from radpano import radenv

PACKAGES = ("snakemake", "pyradiance", "OpenImageIO", "numpy")


def git(base: str, *args: str) -> str:
    """git's output in `base`, stripped; "unknown" when git fails."""
    p = subprocess.run(["git", "-C", base, *args], capture_output=True, text=True)
    return p.stdout.strip() if p.returncode == 0 else "unknown"


def sha256(path: Path) -> str:
    """The file's SHA-256, hex."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def provenance(tools: str, radiance: str, base: str, size: Any, device: Any,
               config: Any) -> dict[str, Any]:
    """The facts: every file of the `tools` folder hashed, the project at `base`, the
    Radiance version string, the panorama size, the device and the config as given."""
    hashes = {p.name: sha256(p) for p in sorted(Path(tools).iterdir()) if p.is_file()}
    rtrace = subprocess.run(["which", "rtrace"], capture_output=True, text=True).stdout.strip()
    in_source_build = bool(rtrace) and Path(rtrace).resolve().is_relative_to(
        radenv.SOURCE_PREFIX.resolve())
    cc = subprocess.run([os.environ.get("CC", "cc"), "--version"], capture_output=True,
                        text=True).stdout.splitlines()
    return {
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "radiance": radiance,
        "rtrace": rtrace,
        # Radiance built from source (make radiance): the source, its checksums, the
        # libtiff it linked, the compiler (build/radiance/build.json); null otherwise
        "radiance_build": radenv.source_build() if in_source_build else None,
        # where Radiance found cal, data and picture files: "." and the project's cal/,
        # the scene's folder, Radiance's lib/, then the user's own RAYPATH (radenv.raypath)
        "raypath": [p for p in os.environ.get("RAYPATH", "").split(os.pathsep) if p],
        "project_commit": git(base, "rev-parse", "HEAD"),
        "project_dirty": git(base, "status", "--porcelain", "--untracked-files=no") != "",
        "tools_sha256": hashes,
        "compiler": cc[0] if cc else "unknown",
        "python": platform.python_version(),
        "packages": {p: metadata.version(p) for p in PACKAGES},
        "platform": platform.platform(),
        # the absolute facts the results' headers leave out (they name relative paths)
        "host": platform.node(),
        "workdir": os.getcwd(),
        "project_dir": str(Path(base).resolve()),
        "source_date_epoch": os.environ.get("SOURCE_DATE_EPOCH"),
        "panorama": size,
        "device": device,
        "config": config,
    }
