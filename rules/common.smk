# Functions the rules share: command lines from the config (no rule lives here).

PLAN = f"{RES}/plan.json"          # rtrace options: the plan's (user pins included)

# A costly job's shell command, timed exactly: bash's `time` of the whole pipeline (user
# and system time of every process in it, which Snakemake's sampling `benchmark:` misses
# in part) into {output.cpu} as "wall_s user_s sys_s"; the pipeline's own stderr is kept.
TIMED = ("TIMEFORMAT='%R %U %S'; {{{{ time {{{{ {0}; }}}} 2>&3; }}}} 3>&2 "
         "2> {{output.cpu}}")


def pmap_of(variant):
    """The photon map of an octree variant (rules/pmap.smk): an input of every rule that
    traces that octree with the plan's options (empty when the plan uses none)."""
    return f"{RES}/pmap/{variant}.gpm"


def plan_opts(wildcards, input):
    """The plan's rtrace options as one string (for shell rules), -ap naming input.pmap."""
    return " ".join(planner.plan_options(input.plan, getattr(input, "pmap", None)))


def plan_list(wildcards, input):
    """The plan's rtrace options as a list (for script rules), -ap naming input.pmap."""
    return planner.plan_options(input.plan, getattr(input, "pmap", None))


def calibration_input(wildcards):
    """The calibrated luminaire needs the fitted flux factor; the nominal one nothing."""
    return {"calibration": f"{RES}/calibration.json"} if wildcards.variant == "calibrated" else {}


def filter_command(factor, radius):
    """Stages C-E: gaussfilt (photometric, wrapped seam, eyes apart) or the paper's pfilt."""
    if config["filter"] == "gaussfilt":
        return f"{TOOLS}/gaussfilt -stack 2 -wrap -x /{factor} -y /{factor} -r {radius}"
    return f"pfilt -x /{factor} -y /{factor} -r {radius}"


def tonemap_command():
    """Stage T: devtone (solid-angle weighted) or normtiff, with the device's flags."""
    flags = f"{config['tonemap_flags']} {wc.device_flags(DEV)}".strip()
    if config["tonemap"] == "devtone":
        weight = " -w -stack 2" if config["tonemap_solid_angle"] else ""
        return f"{TOOLS}/devtone {flags}{weight}"
    return f"normtiff {flags}"


# The renders' helpers (VIEW, VP, RENDERS are set at the top of rules/render.smk).

def render_size(name):
    factor = RENDERS[name][0]
    return W * factor, H * factor


def ray_command(w, h, y0, y1, jitter):
    """Rays for rows y0..y1-1 of a w x h stereo picture, and their format letter for
    rtrace's -f option (f: binary float, a: text)."""
    if config["raygen"] == "eqrays":
        cmd = (f"{TOOLS}/eqrays -x {w} -y {h} -vp {VP[0]} {VP[1]} {VP[2]} "
               f"-ipd {VIEW['ipd']} -ex {VIEW['ex']} -ez {VIEW['ez']} -rows {y0} {y1}")
        jit = f" -j {jitter} -seed {config['seed']}" if jitter else ""
        return f"{cmd}{jit} -ff", "f"
    # Radiance's reference path: cnt | rcalc with view360stereo.cal (jittered: the paper's
    # equation (1), in cal/view360stereo_jitter.cal); rcalc's `cond` keeps the tile's rows
    cal = "view360stereo_jitter.cal" if jitter else "view360stereo.cal"
    e = (f"XD:{w};YD:{h};X:{VP[0]};Y:{VP[1]};Z:{VP[2]};"
         f"IPD:{VIEW['ipd']};EX:{VIEW['ex']};EZ:{VIEW['ez']}")
    if jitter:
        e += f";J:{jitter / 2}"
    if (y0, y1) != (0, h):
        e += f";cond=if($1-{y0}+.5,{y1}-.5-$1,-1)"
    return f"cnt {h} {w} | rcalc -f {cal} -e '{e}'", "a"


def tiles_of(name):
    return wc.tile_ranges(render_size(name)[1], config["tiles"])
