"""Rule script: results/<scene>/provenance.json — how the results were made."""
import datetime
import hashlib
import json
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path


def git(base: str, *args: str) -> str:
    p = subprocess.run(["git", "-C", base, *args], capture_output=True, text=True)
    return p.stdout.strip() if p.returncode == 0 else "unknown"


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def provenance(params) -> dict:
    tools = {p.name: sha256(p) for p in sorted(Path(params.tools).iterdir()) if p.is_file()}
    cc = subprocess.run([os.environ.get("CC", "cc"), "--version"], capture_output=True,
                        text=True).stdout.splitlines()
    return {
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "radiance": params.radiance,
        "rtrace": subprocess.run(["which", "rtrace"], capture_output=True, text=True).stdout.strip(),
        "project_commit": git(params.base, "rev-parse", "HEAD"),
        "project_dirty": git(params.base, "status", "--porcelain", "--untracked-files=no") != "",
        "tools_sha256": tools,
        "compiler": cc[0] if cc else "unknown",
        "python": platform.python_version(),
        "packages": {p: metadata.version(p) for p in
                     ("snakemake", "pyradiance", "OpenImageIO", "numpy")},
        "platform": platform.platform(),
        # the absolute facts the results' headers leave out (they name relative paths)
        "host": platform.node(),
        "workdir": os.getcwd(),
        "project_dir": str(Path(params.base).resolve()),
        "source_date_epoch": os.environ.get("SOURCE_DATE_EPOCH"),
        "panorama": params.size,
        "device": params.device,
        "config": params.config,
    }


if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    doc = provenance(sm.params)
    Path(sm.output[0]).write_text(json.dumps(doc, indent=2, default=str) + "\n")
    with open(sm.log[0], "w") as log:
        print(f"commit {doc['project_commit']}, {doc['radiance']}", file=log)
