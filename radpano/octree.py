"""A scene's octree, built as rad would build it from the model's folder.

Contract: `build_octree(lum, files, scene_dir, out, log, env)` expands the scene (the
luminaires first, then the files, as oconv reads them: radscene.expand, inline commands
run from `scene_dir`), checks that every file its primitives name is found as Radiance
would find it from the model's folder (radpano.scenefiles) and that no inline command
failed, then runs `oconv -f` from `scene_dir`:

- on the scene's own files (luminaires on standard input), so the octree's header names
  them as the model does, when no primitive names a file relative to the current folder;
- on the expanded scene with those `./`, `../` names made absolute (scenefiles.relocate),
  when one does: rtrace and mkpmap run in the working directory, and would otherwise
  look for `./pics/wall.hdr` there. (Its reals are xform's, 12 significant digits.)

It raises OctreeError (nothing written at `out`) naming every missing file, the failed
command, or oconv's fatal line whole; the log gets the checks and oconv's messages.
"""
from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Mapping

from radpano import lamps, radenv, scenefiles, sunsplat
from radpano.lightgroups import darken
from radpano.radscene import PlanError, parse, run_xform
from radpano.sky import replace_model_sky


class OctreeError(RuntimeError):
    """The scene cannot be made into an octree."""


def expand_checked(lum: str, files: list[str], scene_dir: str,
                   env: Mapping[str, str]) -> tuple[str, list[str], str]:
    """(expanded text, messages of what is missing, xform's stderr)."""
    p = run_xform([str(Path(lum).resolve()), *files], scene_dir, dict(env))
    if p.returncode != 0:
        raise OctreeError(f"scene: xform (in {scene_dir}) failed on "
                          f"{' '.join(files)}: {radenv.radiance_error(p.stderr)}")
    try:
        prims = parse(p.stdout, "xform output")
    except PlanError as exc:
        raise OctreeError(f"scene: {exc}") from exc
    return p.stdout, scenefiles.check(prims, files, Path(scene_dir), env, p.stderr), p.stderr


def build_octree(lum: str, files: list[str], scene_dir: str, out: str, log: str,
                 env: Mapping[str, str], dark: list[str] | None = None,
                 sky: str | None = None, hide: list[str] | None = None,
                 hide_surfaces: list[str] | None = None) -> None:
    """The octree at `out` (see the module's docstring); `dark`: source materials of the
    scene's files whose emission is set to 0 (a light group's render: the expanded scene,
    those sources darkened, on standard input); `sky`: a sky file (radpano.sky) that
    replaces the model's own distant sources (every `source` primitive), first in the
    expanded scene on standard input; `hide`: sun materials made invisible to all but
    shadow rays (radpano.sunsplat.hide: their light is added to the stages by its share
    of each pixel); `hide_surfaces`: the small lamps' surfaces (radpano.lamps.surface_key)
    given a hidden copy of their material (radpano.lamps.hide_surfaces), the same way."""
    text, missing, xerr = expand_checked(lum, files, scene_dir, env)
    out_abs = Path(out).resolve()
    with open(log, "w") as lg:
        if xerr.strip():
            print(f"xform: {xerr.strip()}", file=lg)
        for m in missing:
            print(f"ERROR: {m}", file=lg)
        if missing:
            raise OctreeError("scene: " + "; ".join(missing))
        prims = parse(text, "xform output")
        tmp = out_abs.with_name(out_abs.name + ".tmp")
        if sky:
            prims, dropped = replace_model_sky(prims)
            print(f"sky {sky} in place of the model's distant sources: "
                  f"{' '.join(dropped) or '(none)'}", file=lg)
            prims = [*parse(Path(sky).read_text(), sky), *prims]
        if dark:
            print(f"dark in this light group's render: {' '.join(dark)}", file=lg)
            prims = darken(prims, set(dark))
        if hide:
            print(f"suns hidden from view rays (their light is added by its share of each "
                  f"pixel): {' '.join(hide)}", file=lg)
            prims = sunsplat.hide(prims, set(hide))
        if hide_surfaces:
            print(f"{len(hide_surfaces)} lamp surface(s) smaller than the pixel limit hidden "
                  "from view rays (their light is added by its share of each pixel)",
                  file=lg)
            prims = lamps.hide_surfaces(prims, set(hide_surfaces))
        if dark or sky or hide or hide_surfaces or scenefiles.needs_relocation(prims):
            names = sorted({r.name for r in scenefiles.references(prims)
                            if r.name.startswith(".")})
            if names:
                print(f"files named relative to the model's folder, made absolute from "
                      f"{scene_dir}: {' '.join(names)}", file=lg)
            stdin = scenefiles.write_scene(scenefiles.relocate(prims, scene_dir))
            cmd = ["oconv", "-f", "-"]
        else:
            stdin = Path(lum).read_text()
            cmd = ["oconv", "-f", "-", *files]
        with open(tmp, "wb") as fo:
            p = subprocess.run(cmd, cwd=scene_dir, env=dict(env), input=stdin.encode(),
                               stdout=fo, stderr=subprocess.PIPE)
        err = p.stderr.decode(errors="replace")
        lg.write(err)
        if p.returncode != 0:
            tmp.unlink(missing_ok=True)
            raise OctreeError(f"scene: oconv (in {scene_dir}) failed "
                              f"({p.returncode}): {radenv.radiance_error(err)}")
        os.replace(tmp, out_abs)
