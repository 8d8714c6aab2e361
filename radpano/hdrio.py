"""Small helpers to move pictures between numpy and Radiance's own tools.

Reading and writing go through Radiance's `pvalue` (or OpenImageIO), never through a
hand-written parser: tests compare our C library against Radiance itself.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

LUM_WEIGHTS = np.array([0.265105820, 0.670105820, 0.064788360])
EFFICACY = 179.0


def luminance(rgb: np.ndarray, exposure: float = 1.0) -> np.ndarray:
    """cd/m² of RGB radiance values (docs/DESIGN.md §A)."""
    return EFFICACY * (rgb @ LUM_WEIGHTS) / exposure


def to_rgbe(rgb: np.ndarray) -> np.ndarray:
    """Radiance's encoding (docs/DESIGN.md §A) of an H×W×3 float picture → H×W×4 bytes.

    Written from the spec in numpy, independent of the C library, so tests can check the
    C encoder against it."""
    rgb = np.asarray(rgb, dtype=np.float64)
    m = rgb.max(axis=-1)
    ok = m > 1e-32
    f, e = np.frexp(np.where(ok, m, 1.0))
    s = np.where(ok, f * 256.0 / np.where(ok, m, 1.0), 0.0)
    out = np.zeros(rgb.shape[:-1] + (4,), np.uint8)
    for c in range(3):
        out[..., c] = np.where(ok & (rgb[..., c] > 0), rgb[..., c] * s, 0).astype(np.uint8)
    out[..., 3] = np.where(ok, e + 128, 0).astype(np.uint8)
    return out


def header_info(path: Path, env: dict[str, str]) -> dict[str, object]:
    """EXPOSURE product, the header lines and size (via getinfo and the resolution line)."""
    text = subprocess.run(["getinfo", str(path)], env=env, capture_output=True, text=True,
                          check=True).stdout
    exposure = 1.0
    lines = []
    for line in text.splitlines():
        s = line.strip()
        lines.append(s)
        if s.startswith("EXPOSURE="):
            exposure *= float(s.split("=", 1)[1])
    dim = subprocess.run(["getinfo", "-d", str(path)], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    # "file: -Y H +X W"
    h, w = int(dim[-3]), int(dim[-1])
    return {"exposure": exposure, "lines": lines, "width": w, "height": h}


def read_with_pvalue(path: Path, env: dict[str, str]) -> np.ndarray:
    """H×W×3 float64 of the stored values (EXPOSURE not undone), via pvalue -h -H -df."""
    info = header_info(path, env)
    raw = subprocess.run(["pvalue", "-h", "-H", "-o", "-df", str(path)], env=env,
                         capture_output=True, check=True).stdout
    arr = np.frombuffer(raw, dtype=np.float32).astype(np.float64)
    # pvalue -o prints original values: it undoes EXPOSURE; redo it to get stored values
    arr = arr * info["exposure"]
    return arr.reshape(info["height"], info["width"], 3)


def write_with_pvalue(path: Path, rgb: np.ndarray, env: dict[str, str],
                      header: list[str] | None = None) -> None:
    """Write an H×W×3 picture with pvalue -r; extra header lines are inserted after the magic."""
    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    h, w, _ = rgb.shape
    out = subprocess.run(["pvalue", "-r", "-h", "-df", "-y", str(h), "+x", str(w)], env=env,
                         input=rgb.tobytes(), capture_output=True, check=True).stdout
    if header:
        # pvalue -h writes a minimal header of its own: add ours after its first line
        nl = out.index(b"\n")
        extra = "".join(line.rstrip("\n") + "\n" for line in header).encode()
        out = out[: nl + 1] + extra + out[nl + 1:]
    Path(path).write_bytes(out)


def read_cd(path: Path | str, env: dict[str, str]) -> np.ndarray:
    """H×W×3 in cd/m² units per channel (EXPOSURE undone, × 179)."""
    info = header_info(Path(path), env)
    return read_with_pvalue(Path(path), env) * EFFICACY / info["exposure"]


def read_luminance(path: Path | str, env: dict[str, str]) -> np.ndarray:
    """H×W luminance in cd/m² (EXPOSURE undone)."""
    info = header_info(Path(path), env)
    return luminance(read_with_pvalue(Path(path), env), info["exposure"])
