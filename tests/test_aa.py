"""Stage F's tools (tools/adaptive/aa.h): eqrays -list (a subset of D's rays), aamark (the first
pass and the refinement criterion) and aasplat (E's Gaussian over the samples present).

The pass files are built here as rtrace writes them (`-ff -ovLNm`: 7 native floats and
a tab-ended modifier name per ray), on synthetic pictures; aasplat is compared with
gaussfilt on the same samples.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import run, tool
from radpano import hdrio

F = 3


def rays_fd(*args, check=True):
    p = run([tool("eqrays"), *map(str, args), "-fd"], check=check)
    return np.frombuffer(p.stdout, dtype=np.float64).reshape(-1, 6)


def write_list(path: Path, rc) -> Path:
    path.write_text("".join(f"{r} {c}\n" for r, c in rc))
    return path


def write_samples(path: Path, rgb, dist, nrm, mods) -> Path:
    """rtrace -ff -ovLNm's records: R G B, distance, normal (floats), modifier + tab."""
    out = bytearray()
    for k in range(len(rgb)):
        out += np.array([*rgb[k], dist[k], *nrm[k]], dtype=np.float32).tobytes()
        out += mods[k].encode() + b"\t"
    path.write_bytes(bytes(out))
    return path


def pixel_bytes(path: Path) -> bytes:
    """A picture's pixels as flat RGBE bytes (rgbecat -flat), without its header."""
    data = run([tool("rgbecat"), "-flat", str(path)]).stdout
    head, sep, rest = data.partition(b"\n\n")
    return rest.split(b"\n", 1)[1]


class Grid:
    """A synthetic scene on D's grid (fH × fW subpixels): colour, distance, normal,
    modifier per subpixel; pass files of any subset of it."""

    def __init__(self, W: int, H: int, lum: float = 50.0):
        self.W, self.H = W, H
        self.rgb = np.full((F * H, F * W, 3), lum / 179.0, dtype=np.float32)
        self.dist = np.full((F * H, F * W), 2.0, dtype=np.float32)
        self.nrm = np.zeros((F * H, F * W, 3), dtype=np.float32)
        self.nrm[..., 2] = 1.0
        self.mod = np.full((F * H, F * W), "wall", dtype=object)

    def files(self, tmp_path: Path, rc, name: str) -> list[str]:
        rc = sorted(rc)
        r = np.array([x[0] for x in rc])
        c = np.array([x[1] for x in rc])
        lst = write_list(tmp_path / f"{name}.list", rc)
        smp = write_samples(tmp_path / f"{name}.smp", self.rgb[r, c], self.dist[r, c],
                            self.nrm[r, c], list(self.mod[r, c]))
        return [str(lst), str(smp)]

    def all(self):
        return [(r, c) for r in range(F * self.H) for c in range(F * self.W)]


def first_pass(tmp_path, W, H, *extra, seed=0):
    p = run([tool("aamark"), "-x", str(W), "-y", str(H), *map(str, extra), "-first",
             "-seed", str(seed)])
    rc = [tuple(map(int, ln.split())) for ln in p.stdout.decode().splitlines()]
    return rc


def marks(W, H, files, *extra) -> np.ndarray:
    p = run([tool("aamark"), "-x", str(W), "-y", str(H), *map(str, extra), "-marks", *files])
    rows = p.stdout.decode().split()
    assert len(rows) == H and all(len(r) == W for r in rows)
    return np.array([[int(ch) for ch in r] for r in rows])


def refine(W, H, files, *extra) -> list[tuple[int, int]]:
    p = run([tool("aamark"), "-x", str(W), "-y", str(H), *map(str, extra), *files])
    assert p.stderr.decode().startswith("aamark: ")
    return [tuple(map(int, ln.split())) for ln in p.stdout.decode().splitlines()]


# ------------------------------------------------------------------ eqrays -list

@settings(max_examples=15, deadline=None)
@given(W=st.integers(2, 12), h=st.integers(1, 6), jitter=st.sampled_from([0, 0.67, 1.2]),
       seed=st.integers(0, 1000), compat=st.booleans(), data=st.data())
def test_list_rays_are_the_whole_pictures_rays(tmp_path_factory, W, h, jitter, seed,
                                               compat, data):
    H = 2 * h
    opts = ["-x", W, "-y", H, "-vp", "0.3", "-1", "1.2", "-j", jitter]
    if not compat:
        opts += ["-seed", seed, "-pole", "20", "75"]
    else:
        opts += ["-compat"]
    whole = rays_fd(*opts)
    pick = sorted(data.draw(st.sets(st.integers(0, W * H - 1), min_size=1)))
    d = tmp_path_factory.mktemp("list")
    lst = write_list(d / "l.txt", [(i // W, i % W) for i in pick])
    sub = rays_fd(*opts, "-list", lst)
    assert sub.tobytes() == whole[pick].tobytes()      # the same bits, in the list's order
    cut = data.draw(st.integers(1, H))
    tiles = [rays_fd(*opts, "-list", lst, "-rows", y0, y1)
             for y0, y1 in ((0, cut), (cut, H)) if y0 < y1]
    assert b"".join(t.tobytes() for t in tiles) == sub.tobytes()


@pytest.mark.parametrize("text,named", [
    ("0 1\n0 1\n", "line 2"), ("1 0\n0 5\n", "line 2"), ("0 9\n", "outside"),
    ("0 1 2\n", "extra text"), ("zero one\n", "expected"), ("4 0\n", "outside")])
def test_list_refuses_bad_lines(tmp_path, text, named):
    lst = tmp_path / "l.txt"
    lst.write_text(text)
    p = run([tool("eqrays"), "-x", "6", "-y", "4", "-list", str(lst)], check=False)
    assert p.returncode == 1 and named in p.stderr.decode(), p.stderr.decode()
    assert str(lst) in p.stderr.decode()


# ------------------------------------------------------------------ the first pass

def test_first_pass_is_stratified_and_deterministic(tmp_path):
    W, H = 12, 12
    rc = first_pass(tmp_path, W, H, "-stack", 2, seed=4)
    assert rc == sorted(rc) and len(rc) == W * H
    pix = {(r // F, c // F) for r, c in rc}
    assert len(pix) == W * H                                  # one subpixel per pixel
    sub = np.zeros((H, W), dtype=int)
    for r, c in rc:
        sub[r // F, c // F] = (r % F) * F + c % F
    for panel in range(2):
        for br in range(0, H // 2, F):
            for bc in range(0, W, F):
                block = sub[panel * H // 2 + br:panel * H // 2 + br + F, bc:bc + F]
                assert sorted(block.ravel()) == list(range(F * F))   # each subpixel once
    assert first_pass(tmp_path, W, H, "-stack", 2, seed=4) == rc
    assert first_pass(tmp_path, W, H, "-stack", 2, seed=5) != rc


# ------------------------------------------------------------------ the criterion

W8, H8 = 16, 8


def first_files(tmp_path, g: Grid, *extra):
    return g.files(tmp_path, first_pass(tmp_path, g.W, g.H, *extra), "p0")


def test_flat_picture_refines_nothing(tmp_path):
    g = Grid(W8, H8)
    files = first_files(tmp_path, g, "-stack", 2)
    assert refine(W8, H8, files, "-stack", 2, "-wrap") == []
    assert not marks(W8, H8, files, "-stack", 2, "-wrap").any()


def test_step_edge_is_found_on_both_sides(tmp_path):
    g = Grid(W8, H8)
    g.rgb[:, F * 8:] *= 2.0                     # output columns 8.. twice as bright
    m = marks(W8, H8, first_files(tmp_path, g), "-nogeom")
    assert (m[:, [7, 8]] == 1).all() and (np.delete(m, [7, 8], axis=1) == 0).all()
    # refining lists every untraced subpixel of the marked pixels, dilated by -d 1
    listed = refine(W8, H8, first_files(tmp_path, g), "-nogeom", "-d", 1)
    assert {c // F for _, c in listed} == {6, 7, 8, 9}
    assert len(listed) == H8 * 4 * (F * F - 1)


def test_contrast_is_perceptual_not_linear(tmp_path):
    # the same 1 cd/m² step: a contrast in a dark corner, nothing next to a bright lamp
    for base, found in ((2.0, True), (3000.0, False)):
        g = Grid(W8, H8, lum=base)
        g.rgb[:, F * 8:] = (base + 1.0) / 179.0
        m = marks(W8, H8, first_files(tmp_path, g), "-nogeom")
        assert m.any() == found, base
        m = marks(W8, H8, first_files(tmp_path, g), "-nogeom", "-e", "log")
        assert m.any() == found, base


def test_equal_luminance_edge_found_by_geometry(tmp_path):
    g = Grid(W8, H8)
    g.nrm[:, F * 8:] = [1.0, 0.0, 0.0]          # a corner: the same brightness, turned
    files = first_files(tmp_path, g)
    m = marks(W8, H8, files)
    assert (m[:, [7, 8]] == 2).all() and (np.delete(m, [7, 8], axis=1) == 0).all()
    assert not marks(W8, H8, files, "-nogeom").any()
    g = Grid(W8, H8)
    g.mod[:, F * 8:] = "poster"                 # another material, the same brightness
    assert (marks(W8, H8, first_files(tmp_path, g))[:, [7, 8]] == 2).all()
    g = Grid(W8, H8)
    g.dist[:, F * 8:] = 3.0                     # a step in depth
    assert (marks(W8, H8, first_files(tmp_path, g))[:, [7, 8]] == 2).all()


def test_geometry_inside_a_pixel_marks_it(tmp_path):
    # pixel (4, 8)'s right subpixel column faces another way; its first sample (top left)
    # and its neighbours' agree: only its own samples, once refined, show the edge
    g = Grid(W8, H8)
    g.nrm[F * 4:F * 5, F * 8 + 2] = [0.0, 1.0, 0.0]
    p0 = g.files(tmp_path, [(F * r, F * c) for r in range(H8) for c in range(W8)], "p0")
    assert not marks(W8, H8, p0).any()
    p1 = g.files(tmp_path, [(F * 4 + i, F * 8 + j) for i in range(F) for j in range(F)
                            if i or j], "p1")
    m = marks(W8, H8, p0 + p1)
    assert m[4, 8] == 2 and m.sum() == 2
    assert not marks(W8, H8, p0 + p1, "-nogeom").any()


def test_thin_line_is_found(tmp_path):
    g = Grid(W8, H8)
    g.rgb[:, F * 5:F * 6] /= 4.0                # one output column darker
    m = marks(W8, H8, first_files(tmp_path, g), "-nogeom")
    assert (m[:, 4:7] == 1).all() and not m[:, :4].any() and not m[:, 7:].any()


def test_seam_wraps_only_with_wrap(tmp_path):
    g = Grid(W8, H8)
    g.rgb[:, :F] *= 3.0                         # the first column, next to the last one
    files = first_files(tmp_path, g)
    m = marks(W8, H8, files, "-nogeom", "-wrap")
    assert (m[:, [0, 1, W8 - 1]] == 1).all()
    m = marks(W8, H8, files, "-nogeom")
    assert (m[:, [0, 1]] == 1).all() and not m[:, W8 - 1].any()
    listed = refine(W8, H8, files, "-nogeom", "-wrap", "-d", 1)
    assert {c // F for _, c in listed} == {W8 - 2, W8 - 1, 0, 1, 2}


def test_eye_split_is_no_edge_with_stack_2(tmp_path):
    g = Grid(W8, H8)
    g.rgb[F * H8 // 2:] *= 5.0                  # the right eye brighter than the left
    files = first_files(tmp_path, g, "-stack", 2)
    assert not marks(W8, H8, files, "-stack", 2, "-nogeom").any()
    assert refine(W8, H8, files, "-stack", 2, "-nogeom", "-d", 2) == []
    m = marks(W8, H8, files, "-nogeom")         # one panel: the midline is an edge
    assert (m[[H8 // 2 - 1, H8 // 2]] == 1).all()


def test_solid_angle_spares_the_poles(tmp_path):
    W, H = 16, 32
    g = Grid(W, H)
    g.nrm[:, F * 8:] = [1.0, 0.0, 0.0]          # a vertical edge from pole to pole
    files = first_files(tmp_path, g)
    plain = marks(W, H, files)
    weighted = marks(W, H, files, "-w")
    lat = 90 - (np.arange(H) + 0.5) * 180 / H
    assert plain[:, 8].all()
    # a geometry edge counts 4 thresholds, weighed by min(1, 3 cos(latitude)): kept where
    # 12 cos(latitude) >= 1, dropped nearer the poles
    keep = np.minimum(1, F * np.cos(np.radians(lat))) * 4 >= 1
    assert (weighted[:, 8].astype(bool) == keep).all() and not keep.all()
    # a contrast just above the threshold is kept only below acos(1/3) = 70.5°
    g = Grid(W, H)
    g.rgb[:, F * 8:] *= 1.2
    files = first_files(tmp_path, g)
    weighted = marks(W, H, files, "-w", "-nogeom")
    keep = np.cos(np.radians(lat)) >= 1 / F
    assert (weighted[:, 8].astype(bool) == keep).all() and not keep.all()


def test_refinement_grows_along_what_it_finds(tmp_path):
    # a sub-pixel feature: one subpixel of pixel (4, 8) is a bright spot. Once the pixels
    # round it are refined, the spot's pixel stands out (and its own samples differ), so
    # it and its 8 neighbours are marked; growing them lists only what was never traced
    g = Grid(W8, H8)
    g.rgb[F * 4 + 1, F * 8 + 1] *= 20.0
    r0 = first_pass(tmp_path, W8, H8)
    p0 = g.files(tmp_path, r0, "p0")
    rc1 = [(r, c) for r in range(F * 3, F * 6) for c in range(F * 7, F * 10)
           if (r, c) not in set(r0)]
    p1 = g.files(tmp_path, rc1, "p1")
    m = marks(W8, H8, p0 + p1, "-nogeom", "-d", 0)
    assert m[4, 8] == 1 and (m[3:6, 7:10] == 1).all() and m.sum() == 9
    again = refine(W8, H8, p0 + p1, "-nogeom", "-d", 1)
    assert not (set(r0) | set(rc1)) & set(again)
    ring = {(y, x) for y in range(2, 7) for x in range(6, 11)} - \
        {(y, x) for y in range(3, 6) for x in range(7, 10)}
    assert {(r // F, c // F) for r, c in again} == ring
    assert len(again) == len(ring) * (F * F - 1)


# ------------------------------------------------------------------ the reconstruction

def gaussfilt_of(tmp_path, g: Grid, *opts) -> bytes:
    """gaussfilt of the whole grid as a picture (the samples as D's render holds them)."""
    files = g.files(tmp_path, g.all(), "all")
    # the render: aasplat's store encodes each float as rtrace -ffc would; a picture of
    # the same bytes: rgbecat -r of the decoded floats re-encodes them identically
    hdr = tmp_path / "render.hdr"
    flat = g.rgb.astype(np.float32)
    raw = tmp_path / "render.f32"
    raw.write_bytes(flat.tobytes())
    run(["sh", "-c", f"{tool('rgbecat')} -r {F * g.W} {F * g.H} < {raw} > {hdr}"])
    out = tmp_path / "E.hdr"
    run(["sh", "-c", f"{tool('gaussfilt')} {' '.join(map(str, opts))} -x /{F} -y /{F} "
         f"{hdr} > {out}"])
    return pixel_bytes(out), files


@pytest.mark.parametrize("W,H,stack,wrap", [(16, 8, 2, True), (12, 10, 1, False),
                                            (7, 6, 2, True), (20, 4, 2, False)])
def test_every_subpixel_traced_equals_gaussfilt_bit_for_bit(tmp_path, W, H, stack, wrap):
    rng = np.random.default_rng(W * H)
    g = Grid(W, H)
    g.rgb[:] = np.exp(rng.normal(0, 2, g.rgb.shape)).astype(np.float32)
    opts = ["-stack", stack, "-r", 0.55] + (["-wrap"] if wrap else [])
    expect, files = gaussfilt_of(tmp_path, g, *opts)
    out = tmp_path / "F.hdr"
    run(["sh", "-c", f"{tool('aasplat')} -x {W} -y {H} {' '.join(map(str, opts))} "
         f"{' '.join(files)} > {out}"])
    assert pixel_bytes(out) == expect


def rgbe_grey(v: float) -> float:
    """A grey value through RGBE and back: hdrio.to_rgbe's bytes (mantissa truncated to
    8 bits), read at the middle of their step (Radiance's colr_color)."""
    b = hdrio.to_rgbe(np.array([[[v, v, v]]]))[0, 0]
    return (int(b[0]) + 0.5) * 2.0 ** (int(b[3]) - 136)


def read_pixels(path: Path, shape) -> np.ndarray:
    b = np.frombuffer(pixel_bytes(path), dtype=np.uint8).reshape(*shape, 4).astype(float)
    scale = np.where(b[..., 3] > 0, np.ldexp(1.0, (b[..., 3] - 136).astype(int)), 0)
    return (b[..., :3] + 0.5) * scale[..., None]


def test_sparse_samples_keep_a_constant_and_normalise(tmp_path):
    W, H = 12, 8
    g = Grid(W, H, lum=179.0 * 0.75)
    files = first_files(tmp_path, g, "-stack", 2)
    out = tmp_path / "F.hdr"
    run(["sh", "-c", f"{tool('aasplat')} -x {W} -y {H} -stack 2 -wrap {' '.join(files)} "
         f"> {out}"])
    px = read_pixels(out, (H, W))
    # no darkening: normalised. RGBE keeps 8 bits of the largest channel (mantissa m >= 128)
    # and decodes at the step's middle: within half a step, 0.5 / 128 = 1/256 relative
    assert np.allclose(px, 0.75, rtol=1 / 256, atol=0)


def test_splat_weights_follow_the_subpixel_place(tmp_path):
    # two samples only in a pixel's window: the output is their Gaussian-weighted mean,
    # each weighed at its subpixel's centre (rho in output pixels)
    W, H = 5, 2
    g = Grid(W, H)
    g.rgb[1, 7] = 1.0                           # pixel (0, 2), subpixel (1, 1): its centre
    g.rgb[1, 9] = 30.0                          # pixel (0, 3), subpixel (1, 0)
    files = g.files(tmp_path, [(1, 7), (1, 9)], "two")
    out = tmp_path / "F.hdr"
    run(["sh", "-c", f"{tool('aasplat')} -x {W} -y {H} {' '.join(files)} > {out}"])
    px = read_pixels(out, (H, W))[0, 2, 0]
    w1, w2 = 1.0, math.exp(-(2 / 3) ** 2 / 0.55 ** 2)   # distances 0 and 2/3 output px
    # the store keeps each sample as RGBE, as a render's picture would (1 -> 1.0039,
    # 30 -> 30.0625); the output is within RGBE's half step, 1/256 relative. With the
    # samples 30 x apart a radius error e moves this pixel by 2 e (d ln px / d ln R)
    want = (w1 * rgbe_grey(1.0) + w2 * rgbe_grey(30.0)) / (w1 + w2)
    assert px == pytest.approx(want, rel=1 / 256)


def test_splat_refuses_a_window_without_samples(tmp_path):
    g = Grid(30, 2)
    files = g.files(tmp_path, [(0, 0)], "one")
    p = run([tool("aasplat"), "-x", "30", "-y", "2", *files], check=False)
    assert p.returncode == 1 and "no sample in its window" in p.stderr.decode()


# ------------------------------------------------------------------ bad pass files

def test_bad_sample_files(tmp_path):
    g = Grid(4, 2)
    rc = [(0, 0), (0, 1), (2, 5)]
    lst, smp = g.files(tmp_path, rc, "p")
    data = Path(smp).read_bytes()
    cases = {
        "short": (data[:-5], "record 3"),
        "long": (data + data[:32], "more records"),
        "no-tab": (data[:-1], "record 3"),
    }
    for name, (bad, needle) in cases.items():
        f = tmp_path / f"{name}.smp"
        f.write_bytes(bad)
        for cmd in ("aamark", "aasplat"):
            p = run([tool(cmd), "-x", "4", "-y", "2", lst, str(f)], check=False)
            assert p.returncode == 1, (cmd, name, p.stderr)
            assert needle in p.stderr.decode() and str(f) in p.stderr.decode(), p.stderr
    # a subpixel traced twice (two passes listing it)
    lst2, smp2 = g.files(tmp_path, [(0, 1)], "again")
    p = run([tool("aasplat"), "-x", "4", "-y", "2", lst, smp, lst2, smp2], check=False)
    assert p.returncode == 1 and "traced before" in p.stderr.decode()
    p = run([tool("aamark"), "-x", "4", "-y", "2", lst], check=False)
    assert p.returncode == 2 and "pairs" in p.stderr.decode()
