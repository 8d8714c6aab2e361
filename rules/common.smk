# Functions the rules share: command lines from the config (no rule lives here).

PLAN = f"{RES}/plan.json"          # rtrace options: the plan's (user pins included)


def plan_opts(wildcards, input):
    """The plan's rtrace options as one string (for shell rules)."""
    return " ".join(planner.plan_options(input.plan))


def plan_list(wildcards, input):
    """The plan's rtrace options as a list (for script rules)."""
    return planner.plan_options(input.plan)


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
