"""The planning policy: the rtrace options a scene's analysis calls for, each with a reason.

Contract: `make_plan(analysis, base, user, ...)` gives option -> {value, reason, source}
in rtrace's order (`ORDER`) and fills `lighting` with the interreflection method;
`rtrace_defaults` reads rtrace's own defaults; `bounces`, `lw_for`, `photon_count` and
`choose_lighting` are its pieces, used alone by the rules and the benchmarks. The scene
is read by radpano.radscene and measured by radpano.enclosure; plan.json is radpano.plan's.

The scene is expanded with `xform` (which runs its inline `!` commands), every primitive is
classified (light sources, materials, mixtures, patterns, textures, surfaces), and from that

- the enclosure's area-weighted diffuse reflectance rho (luminance-weighted RGB, Radiance's
  default primaries), which sets the number of ambient bounces, and
- the light sources' sizes as seen from the viewpoint and from a typical receiver,

the options are derived. Each option ends up with a value, a reason and a source:

  user     set in the config's rtrace block: always wins
  scene    set from what the scene contains
  off      switched off because the scene lacks the effect the option controls
  default  the base value (config), the scene does not decide it

Rules (rtrace semantics as in its manual):
- -dr/-dp: virtual light sources exist only for `mirror`, `prism1` and `prism2` materials.
  With none, -dr 0 and -dp is not passed; with some, -dr = min(number of such surfaces,
  base -dr) (a relay needs another mirror to relay to).
- -ss/-st: specular *sampling* (jittered rays in the highlight's lobe) happens only for
  rough specular reflection or transmission (plastic/metal/trans with specularity > 0 and
  roughness > 0, the anisotropic and data/BSDF types). Pure specular (roughness 0, mirror,
  glass, dielectric) is traced in its one direction whatever -st and -ss say. Without rough
  specular: -ss 0, -st 1 (never sample); with it: the base values.
- -lr: every reflected ray, ambient ones included, counts one level (rtrace -ab 3 -lr 2 drops
  the third bounce), so -lr = -ab + the longest chain of specular/transmitting surfaces, taken
  as their number, bounded by |base -lr|.
- -ds/-dj: an area source is subdivided for shadow testing until each piece's size over its
  distance is below -ds, so -ds only acts on a source whose angular size (largest extent /
  distance) exceeds -ds from the viewpoint or from a typical receiver (the enclosure's mean
  free path 4V/S away). Without such a source, -ds 0 (one shadow ray per source) and -dj 0.
- -ab: in an enclosure of mean reflectance rho the k-th interreflection carries rho^k of the
  source flux, so after n bounces the luminance left out is
      sum_{k>n} rho^k / sum_{k>=0} rho^k = rho^(n+1);
  n is the least bounce count with rho^(n+1) <= target_accuracy, capped at max_bounces
  (the reason then gives the fraction left out). A sky (glow with no direct-source radius)
  is seen by surfaces only through ambient rays: -ab >= 1. -av stays at its base value (0):
  the tail is reported, not guessed.
- The interreflection method (plan["lighting"], the -ap row): when n exceeds
  photon_map.min_bounces, every source is a local one (light, spotlight, IES) and
  specular reflection carries at most photon_map.max_specular of the enclosure's
  reflectance, a global photon map (mkpmap -apg) holds every bounce and rtrace gathers it
  once (-ab 1 -ap file bandwidth): nothing is left out but the density estimate's blur.
  Its photon count is photons_per_m2 x the enclosure's area (bounded by min/max_photons),
  so the radius of a density estimate, sqrt(bandwidth / (pi photons_per_m2)), is the same
  in every scene. Otherwise deep -ab n. A user's -ab (config rtrace.ab) is a method of its
  own: no photon map, the fraction it leaves out reported.
- -lr: every reflected ray, ambient ones included, counts one level, so -lr = -ab + the
  specular chain (below). -lw: with the ambient cache on (-aa > 0) an ambient ray's weight
  is its parent's times 0.5 (Radiance's average reflectance), so the n-th bounce has weight
  0.5^n and -lw must stay below it or that bounce is never traced: -lw = min(base,
  0.5^n / 10).
- Other options (-dt, -dc, -aa, -ar, -ad, -as, -lw, -av, ...) keep the base value.
"""
from __future__ import annotations

import math
import subprocess
from typing import Any, Callable

from radpano.enclosure import Analysis, sig6
from radpano.radscene import PlanError

# the order of the table and of the command line
ORDER = ["dt", "dc", "dj", "ds", "dr", "dp", "ss", "st", "ab", "aa", "ar", "ad", "as", "av",
         "lr", "lw", "ap"]
SCENE_DECIDED = {"dj", "ds", "dr", "dp", "ss", "st", "ab", "lr", "lw", "ap"}


def rtrace_defaults(env: dict[str, str]) -> dict[str, Any]:
    """rtrace's own defaults (`rtrace -defaults`), for the options the plan knows."""
    p = subprocess.run(["rtrace", "-defaults"], env=env, capture_output=True, text=True)
    if p.returncode != 0:
        raise PlanError(f"rtrace -defaults failed: {p.stderr.strip()}")
    out: dict[str, Any] = {}
    for line in p.stdout.splitlines():
        w = line.split("#", 1)[0].split()
        if len(w) >= 2 and w[0].startswith("-") and w[0][1:] in ORDER:
            k = w[0][1:]
            vals = [float(x) for x in w[1:]]
            out[k] = (" ".join(f"{v:g}" for v in vals) if len(vals) > 1 else
                      int(vals[0]) if k in ("dr", "dp", "ab", "ar", "ad", "as", "lr")
                      else vals[0])
    return out


def bounces(rho: float, eps: float, max_bounces: int) -> tuple[int, float, bool]:
    """Least n >= 0 with rho^(n+1) <= eps, capped: (n, rho^(n+1), capped)."""
    if rho <= 0:
        return 0, 0.0, False
    if rho >= 1:
        return max_bounces, 1.0, True
    n = max(0, math.ceil(math.log(eps) / math.log(rho) - 1 - 1e-12))
    capped = n > max_bounces
    n = min(n, max_bounces)
    return n, rho ** (n + 1), capped


# The interreflection method's settings (config plan.photon_map); see the module's docstring.
PHOTON_MAP_DEFAULTS: dict[str, Any] = {
    "use": "auto",              # auto: the plan decides | off: never a photon map
    "min_bounces": 4,           # a photon map only when the target needs more -ab than this
    "max_specular": 0.2,        # ... and specular reflection is at most this share of rho
    "photons_per_m2": 40000,    # stored photons per m2 of enclosure surface
    "bandwidth": 50,            # photons per density estimate (rtrace -ap file bandwidth)
    "min_photons": 100000,
    "max_photons": 20000000,
    "predistribution": 0.02,    # mkpmap -apD (0.25, its default, overflows in the office)
}
LOCAL_SOURCES = {"light", "spotlight", "IES (ies2rad)"}
PMAP_TOKEN = "<pmap>"           # in the -ap value: the photon map of the octree traced
AVGREFL = 0.5                   # Radiance's ambient ray weight factor per level (-aa > 0)


def lw_for(ab: int) -> float:
    """The largest -lw, to three significant digits, that still traces ambient level ab:
    a tenth of that level's ray weight 0.5^ab, rounded down."""
    x = AVGREFL ** ab / 10
    e = math.floor(math.log10(x)) - 2
    return math.floor(x / 10 ** e) * 10 ** e if x > 0 else 0.0


def photon_count(area: float, pm: dict[str, Any]) -> int:
    """Photons for an enclosure: photons_per_m2 x area, within [min_photons, max_photons]."""
    n = round(float(pm["photons_per_m2"]) * area)
    return int(min(max(n, int(pm["min_photons"])), int(pm["max_photons"])))


def choose_lighting(a: Analysis, needed: int, user: dict[str, Any],
                    pm: dict[str, Any]) -> tuple[str, str]:
    """("photon_map" | "ambient", why) for an enclosure that needs `needed` bounces."""
    local = [s for s in a.sources if s["kind"] in LOCAL_SOURCES and not s["distant"]]
    other = [s for s in a.sources if s not in local]
    spec = (a.rho_total - a.rho) / a.rho_total if a.rho_total > 0 else 0.0
    if "ab" in user:
        return "ambient", f"config rtrace.ab pins -ab {user['ab']}: no photon map"
    if pm["use"] == "off":
        return "ambient", "plan.photon_map.use: off"
    if needed <= int(pm["min_bounces"]):
        return "ambient", (f"{needed} bounce(s) reach the target: -ab {needed} is cheap "
                           f"(<= plan.photon_map.min_bounces {pm['min_bounces']})")
    if not local:
        return "ambient", "no local light source to emit photons from"
    if other:
        kinds = sorted({s["kind"] + (" (distant)" if s["distant"] else "") for s in other})
        return "ambient", (f"source(s) of kind {', '.join(kinds)}: mkpmap would need photon "
                           "ports; deep -ab instead")
    if spec > float(pm["max_specular"]):
        return "ambient", (f"specular reflection is {spec:.0%} of the enclosure's "
                           f"(> plan.photon_map.max_specular {pm['max_specular']:g}): "
                           "deep -ab traces it")
    return "photon_map", (f"{needed} bounces needed, {len(local)} local source(s), "
                          f"specular {spec:.0%} of the reflectance")


def fmt_value(v: Any) -> str:
    """An option value as the table shows it: switches + or -, reals %g."""
    if isinstance(v, bool):
        return "+" if v else "-"
    return f"{v:g}" if isinstance(v, float) else str(v)


Put = Callable[[str, Any, str, str], None]      # put(option, value, reason, source)


def _interreflection(a: Analysis, put: Put, user: dict[str, Any], target_accuracy: float,
                     max_bounces: int, pm: dict[str, Any], lighting: dict[str, Any]) -> None:
    """-ab and -ap: deep -ab or a global photon map; `lighting` says which and why."""
    n, left, capped = bounces(a.rho, target_accuracy, max_bounces)
    why = (f"enclosure rho = {a.rho:.3f} (area-weighted diffuse, {a.area:.1f} m2): "
           f"rho^(n+1) = {left:.3g}")
    if capped:
        why += f" > target {target_accuracy:g}; capped at plan.max_bounces {max_bounces}"
    else:
        why += f" <= target {target_accuracy:g}"
    if a.sky and n < 1:
        n, why = 1, why + ("; a sky or glow with radius 0 lights surfaces only through "
                           "ambient rays: >= 1")
    needed = bounces(a.rho, target_accuracy, 10 ** 6)[0]
    method, method_why = choose_lighting(a, needed, user, pm)
    lighting.update({"method": method, "reason": method_why, "bounces_needed": needed})
    if method != "photon_map":
        put("ab", n, why + ("; " + method_why if method_why else ""), "scene")
        return
    photons = photon_count(a.area, pm)
    bw = int(pm["bandwidth"])
    radius = math.sqrt(bw * a.area / (math.pi * photons)) if a.area > 0 else 0.0
    lighting.update({"photons": photons, "bandwidth": bw, "gather_radius_m": sig6(radius),
                     "predistribution": float(pm["predistribution"]), "left_out": 0.0})
    pwhy = (f"enclosure rho = {a.rho:.3f} needs {needed} bounces for "
            f"rho^(n+1) <= {target_accuracy:g}: a global photon map holds every bounce "
            f"({photons} photons over {a.area:.1f} m2, a density estimate of {bw} "
            f"photons spans {100 * radius:.1f} cm), gathered once")
    put("ab", 1, pwhy, "scene")
    put("ap", f"{PMAP_TOKEN} {bw}", f"{method_why}: global photon map "
        f"(mkpmap -apg, {photons} photons), bandwidth {bw}", "scene")


def _is_direct(s: dict[str, Any]) -> bool:
    """Whether a source is shadow-tested (a glow of radius 0 is not a direct source)."""
    return not (s["kind"] in ("glow", "sky (glow)") and s["glow_radius"] <= 0)


def _shadows(a: Analysis, put: Put, base: dict[str, Any], user: dict[str, Any]) -> None:
    """-ds and -dj: subdivide only the sources that look big from a receiver."""
    big = []
    for s in a.sources:
        if s["distant"]:
            ang = s["angular_size_rad"]
        else:
            d = min(s["distance_m"], a.mean_free_path) if a.mean_free_path > 0 else \
                s["distance_m"]
            ang = s["extent_m"] / d if d > 0 else math.pi
        s["receiver_angle_rad"] = sig6(ang)
        if not _is_direct(s):
            continue                     # not a direct source: never shadow-tested
        if ang > float(user.get("ds", base.get("ds", 0.2)) or 0.2):
            big.append(s)
    ds_thr = float(user.get("ds", base.get("ds", 0.2)) or 0.2)
    nsrc = sum(1 for s in a.sources if _is_direct(s))
    if big:
        worst = max(big, key=lambda s: (s["receiver_angle_rad"], s["solid_angle_sr"]))
        why = (f"{len(big)} area source(s) subtend more than {ds_thr:g} rad "
               f"(largest {worst['surface']}: {worst['receiver_angle_rad']:.2f} rad, "
               f"{worst['solid_angle_sr']:.3g} sr from the viewpoint): subdivide them")
        put("ds", base.get("ds"), why, "scene")
        put("dj", base.get("dj"), why.replace("subdivide them", "jitter kept at base"),
            "default" if not base.get("dj") else "scene")
    else:
        why = (f"no source subtends more than {ds_thr:g} rad from the viewpoint or a "
               f"receiver {a.mean_free_path:.2f} m away (4V/S) ({nsrc} source surface(s)): "
               "one shadow ray per source")
        put("ds", 0, why, "off")
        put("dj", 0, why.replace("one shadow ray per source", "nothing to jitter"), "off")


def _virtual_sources(a: Analysis, put: Put, base: dict[str, Any]) -> None:
    """-dr and -dp: relays only where mirrors or prisms make virtual sources."""
    if a.virtual_surfaces:
        nv = len(a.virtual_surfaces)
        dr = min(nv, int(base.get("dr", 2)))
        put("dr", dr, f"{nv} mirror/prism surface(s) ({', '.join(a.virtual_surfaces[:3])}"
            f"{', ...' if nv > 3 else ''}) make virtual sources: {dr} relay(s)", "scene")
        put("dp", base.get("dp"), "virtual sources present: pretest density kept at base",
            "default")
    else:
        put("dr", 0, "no mirror or prism materials: no virtual light sources to relay", "off")
        put("dp", None, "no virtual sources: pretest density unused (not passed)", "off")


def _specular_sampling(a: Analysis, put: Put, base: dict[str, Any]) -> None:
    """-ss and -st: sample highlight lobes only for rough specular materials."""
    if a.rough_specular:
        names = ", ".join(a.rough_specular[:4])
        put("ss", base.get("ss", 1.0), f"rough specular material(s) {names}: sample the "
            "highlight lobes", "scene")
        put("st", base.get("st", 0.15), f"rough specular material(s) {names}: threshold "
            "kept at base", "scene")
    else:
        extra = (f"; pure specular {', '.join(a.pure_specular[:4])} is traced regardless"
                 if a.pure_specular else "")
        put("ss", 0, "no rough specular or transmitting material: nothing to sample" + extra,
            "off")
        put("st", 1, "no rough specular or transmitting material: never sample" + extra,
            "off")


def _limits(a: Analysis, put: Put, opts: dict[str, dict[str, Any]], base: dict[str, Any],
            user: dict[str, Any], ab: int) -> None:
    """-lr (ambient levels + the specular chain) and -lw (keep the deepest level)."""
    cap = abs(int(base.get("lr", 10))) or 10
    chain = min(a.specular_surfaces, cap)
    if chain:
        why = (f"{a.specular_surfaces} specular/transmitting surface(s): chains of up to "
               f"{chain} (bounded by |base -lr| {cap}) + {ab} ambient level(s)")
        put("lr", ab + chain, why, "scene")
    else:
        put("lr", max(ab, 1), f"no specular or transmitting surfaces: {ab} ambient level(s) "
            "(each counts one level), nothing deeper", "scene")
    if "lr" in user and 0 < int(user["lr"]) < ab:
        opts["lr"]["reason"] += f"; WARNING: -lr {user['lr']} < -ab {ab} cuts bounces"

    lw_base = float(base.get("lw", 0.005))
    lw_need = lw_for(ab)
    if lw_base > lw_need:
        put("lw", float(f"{lw_need:.3g}"), f"-ab {ab}: the last ambient level's ray weight is "
            f"{AVGREFL:g}^{ab} = {AVGREFL ** ab:.3g}; base -lw {lw_base:g} would prune it: a "
            "tenth of that", "scene")
    else:
        put("lw", base.get("lw", lw_base), f"base -lw {lw_base:g} <= {AVGREFL:g}^{ab} / 10: "
            "every ambient level the plan asked for is traced", "default")
    if "lw" in user and float(user["lw"]) > AVGREFL ** ab:
        opts["lw"]["reason"] += (f"; WARNING: -lw {user['lw']} > {AVGREFL:g}^{ab}: "
                                 "the deepest ambient levels are never traced")


def make_plan(a: Analysis, base: dict[str, Any], user: dict[str, Any],
              target_accuracy: float, max_bounces: int,
              photon_map: dict[str, Any] | None = None,
              lighting: dict[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """option -> {value, reason, source}; user settings win over everything.

    `lighting`, when given, is filled with the interreflection method (method, reason,
    bounces needed, light left out, and the photon map's settings when there is one)."""
    opts: dict[str, dict[str, Any]] = {}
    pm = {**PHOTON_MAP_DEFAULTS, **(photon_map or {})}
    lighting = {} if lighting is None else lighting

    def put(k: str, value: Any, reason: str, source: str) -> None:
        if k in user:
            opts[k] = {"value": user[k], "source": "user",
                       "reason": f"config rtrace.{k} (the plan says {fmt_value(value)}: "
                                 f"{reason})"}
        else:
            opts[k] = {"value": value, "reason": reason, "source": source}

    # ambient bounces first: -lr depends on them
    _interreflection(a, put, user, target_accuracy, max_bounces, pm, lighting)
    ab = int(opts["ab"]["value"])
    if lighting["method"] == "ambient":
        lighting["left_out"] = sig6(a.rho ** (ab + 1)) if 0 < a.rho < 1 else \
            (1.0 if a.rho >= 1 else 0.0)
    _shadows(a, put, base, user)
    _virtual_sources(a, put, base)
    _specular_sampling(a, put, base)
    _limits(a, put, opts, base, user, ab)
    for k in ORDER:
        if k in opts:
            continue
        if k in user:
            opts[k] = {"value": user[k], "source": "user", "reason": f"config rtrace.{k}"}
        elif k in base:
            opts[k] = {"value": base[k], "source": "default",
                       "reason": "base value: the scene does not decide it"}
    for k in user:                       # user options the plan does not know: passed as is
        if k not in opts:
            opts[k] = {"value": user[k], "source": "user", "reason": f"config rtrace.{k}"}
    return {k: opts[k] for k in [*ORDER, *sorted(set(opts) - set(ORDER))] if k in opts}
