# Functions the rules share: command lines from the config (no rule lives here).

RTRACE = wc.rtrace_options(config["rtrace"]).split()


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
