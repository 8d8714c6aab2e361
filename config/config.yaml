# radpano default configuration: small and fast (finishes in minutes on 2 cores).
# Every default lives here (or in paper.yaml); rules never hard-code one.
# Validated against config/schema.json at start: a wrong key or value fails, naming it.

scene: office                 # a bundled scene (scenes/<scene>/scene.yaml), or a path from
                              # the working directory: a folder with a scene.yaml, a
                              # scene.yaml, or a Radiance .rif (results/<scene name>/)
device: quest2                # config/devices/<device>.yaml: panorama size, gamut, Lmax, gamma
radiance: auto                # auto (make radiance's build where there is one, else the
                              # wheel) | pyradiance (the pinned wheel) | source (make
                              # radiance's build/radiance/) | system (rtrace on your PATH)

# The toolchain. The second choice of each is the paper's exact Radiance path.
raygen: eqrays                # eqrays (exact eye split, pole-safe jitter) | cal (cnt | rcalc)
filter: gaussfilt             # gaussfilt (photometric, seam- and eye-aware) | pfilt
tonemap: devtone              # devtone (solid-angle weighted histogram) | normtiff

# Output panorama: over-under stereo, left eye on top, each eye W x H/2. The size derives
# from the device (horizontal pixels per degree x 360, capped by its platform maximum,
# square), times `scale`; `width` and `height` set it outright instead.
output:
  scale: 0.0222222222         # 5760 x 5760 for the Quest 2 -> 128 x 128

# The headset target (`snakemake --cores 2 headset`, the command a study uses): only what
# the headset needs, at the device's full size, in results/<scene>/<folder>/ — the final
# stage, its validation, stage T of it (TIFF, PNG), its EXR, provenance and the viewer.
# `output` as above (scale 1: the device's own size, 5760 x 5760 for the Quest 2); tiles
# null: the `tiles` below.
headset:
  stage: F                    # F (adaptive) | E (the paper's)
  output:
    scale: 1
  tiles: null
  folder: headset

# What this run makes besides the stages: where, which stage T tone-maps (and the EXR
# exports), which linear stages the viewer shows. The headset target's run sets these to
# headset.folder, headset.stage and that stage alone.
run:
  folder: null                # results/<scene>/<folder>/ (null: results/<scene>/)
  final_stage: E
  viewer_stages: [A, B, C, D, E]
  group: null                 # set by the workflow in a light group's run (below)
  parent: null                # ... and the results folder of the run it belongs to (shared:
                              # its plan, calibration and F passes)
  sky: null                   # set by the workflow in a sky sweep's run: the sky it renders
  calibration_from: null      # ... and the results folder whose calibration it takes

# Daylight (radpano/sky.py): a sky of a place, a date and a time, made by gensky or
# gendaylit, in place of the model's own (its every distant `source`: sky, sun, ground).
# null: the scene's (scene.yaml sky:), else the model's own. A list is a sweep: the first
# sky is this run's, each other one a run of its own in results/<scene>/skies/<name>/.
#   sky: {type: clear | intermediate | overcast | uniform | perez,
#         site: {latitude: 52.52, longitude: 13.40, tz: 1},   # deg N, deg E, h east of UTC
#         date: 06-21, time: "13:00",      # local standard time (or solar_time: "12:00")
#         ground_reflectance: 0.2, north: 0,   # north: deg counter-clockwise from +Y
#         sun: true, turbidity: 2.45, zenith_luminance: null,      # gensky's
#         dni: 600, dhi: 120,              # perez (W/m2), or epw: weather.epw (its hour)
#         name: clear_summer}
sky: null

# Suns conserved (radpano/sunsplat.py, rules/suns.smk): a sun (a light `source` under 10°)
# is hidden from the renders' view rays and its light added to each stage by the share of
# its disc each pixel's solid angle holds, traced from each eye at `samples` points of the
# disc (a square: a k x k stratified grid). false: the sun is traced like any surface (a
# pixel whose ray meets the disc holds its luminance, the others none).
suns: {conserve: true, samples: 1024}

# Small lamps conserved (radpano/lamps.py, rules/suns.smk): a lamp of the model's own files
# (a sphere, polygon, ring or cylinder of a `light` material) whose largest extent spans at
# most `max_pixels` of the output's pixels from the viewpoint is hidden from the renders'
# view rays, as a sun is, and its light added to each stage by the share of it each pixel
# holds, traced from each eye. Larger lamps are traced (enough of the renders' rays meet
# them); a glow or spotlight is always traced.
small_lamps: {conserve: true, max_pixels: 1.0}

# Glare by gaze direction (radpano/glare.py, rules/glare.smk; `snakemake glare`, and with
# `enabled` part of `all`, `study` and `headset`): for each gaze direction (azimuths every
# `azimuth_step_deg` from +X counter-clockwise, as view.forward counts; `elevations_deg`)
# and each eye, a 180° angular fisheye of `resolution` pixels (no finer than the
# panorama's 180°) resampled from `stage` (null: run.final_stage) with its luminance
# conserved (eq2fish), evaluated by evalglare -d (`evalglare`: its extra options, e.g.
# [-b, "2000"] for a fixed source threshold): glare.csv, glare.json, glare.png.
glare:
  enabled: true
  stage: null
  azimuth_step_deg: 15
  elevations_deg: [0]
  resolution: 800
  eyes: [left, right]
  evalglare: []

# Lighting scenes (rules/presets.smk): each light group is rendered once, through the same
# rays and settings as the full scene (the same plan, calibration, stage F samples; its own
# overture and photon map), every other group's sources dark, in results/<scene>/groups/<g>/;
# each preset is then composed from the group pictures (pcomb: no ray traced) into
# results/<scene>/presets/<preset>/: its stages, stage T, its validation where the measured
# points belong to it (the `nominal` preset: every group at its nominal output). Nothing is
# rendered per group while `presets` is empty. The headset viewer composes the groups too
# (a dimmer and a CCT control per group).
lighting:
  groups: null                # null: the scene's (scene.yaml lighting.groups), else one per
                              # luminaire position (luminaire1, ...) and the scene files'
                              # sources by kind (electric, sky, sun). Or name -> one of
                              # {luminaire: [1, 2] | all}, {modifiers: [names]},
                              # {kind: electric | sky | sun}; sources left out: `others`
  presets: null               # null: the scene's; name -> {group | all: {dim: 0-1, cct_k: K}
                              # or {dim, rgb: [r, g, b]}}; a group not named stays nominal
  reference_preset: null      # the viewer's fixed tone mapping while dimming (null: nominal)
  stages: [A, B, C, D, E, F]  # the stages each group renders and each preset composes

# Stages (docs/DESIGN.md): A pixel centres; B jittered; C, D, E jittered at `factor` x the
# output size, reduced by a Gaussian of `radius` output pixels. E reuses D's render.
jitter: 1.2                   # box width in pixels (rpict -pj meaning): the paper's +-0.6
seed: 1                       # eqrays' jitter seed
stages:
  C: {factor: 2, radius: 0.6}
  D: {factor: 3, radius: 0.6}
  E: {factor: 3, radius: 0.55}
  # F: adaptive (rules/adaptive.smk): D's rays, traced only where the criterion asks, and
  # E's Gaussian. Pass 0 traces one stratified subpixel per pixel; each of max_passes
  # refinement passes traces every subpixel of the pixels marked (contrast >= threshold
  # in the encoding: pu = PU21, log = log10 cd/m²; or a geometry edge: normal, distance,
  # modifier, worth geometry_score thresholds), grown by `dilation` pixels, not yet traced.
  F: {threshold: 8, encoding: pu, max_passes: 3, dilation: 1, geometry: true,
      geometry_score: 4, solid_angle: false}

# Rendering in row tiles (each a job: parallel here, spread on a cluster). Each tile starts
# from its own copy of one frozen overture ambient file, traced once at `overture.factor`
# x the output size at pixel centres, so every stage shares one lighting solution; its
# rays are split among `overture.processes` rtrace processes side by side (bands of rows,
# the same bands of both eyes in one process), their ambient files merged into one.
tiles: 4
overture:
  factor: 1
  processes: 2

# Stage T: flags passed to the tone mapper before the device's -p/-u/-g (the paper's -h -s:
# histogram adjustment, mesopic colour, human contrast sensitivity toggled off again).
tonemap_flags: "-h -s"
tonemap_solid_angle: true     # devtone -w -stack 2: the equirect poles do not dominate

# View geometry (view360stereo.cal's parameters); the neck origin is the scene's viewpoint.
view:
  ipd: 0.06                   # inter-pupillary distance, m
  ex: 0.0                     # neck centre to bridge of the nose, m
  ez: 0.0                     # neck centre to eye height, m
  forward: null               # the centre column's direction: azimuth in degrees from +X
                              # (counter-clockwise seen from above) or [x, y, z]; null:
                              # the scene's (a .rif view's -vd, scene.yaml forward), else +X
  name: null                  # a .rif's view= by name (null: its first view)
  pole_merge:                 # the eyes' separation faded to 0 toward zenith and nadir
    from_deg: 60              # (smoothstep of |latitude|: full up to 60°, none from 75°),
    to_deg: 75                # as Blender's stereo panoramas do; null: full everywhere

# rtrace options you pin: they always win over the plan (and are reported as yours).
# Keys are rtrace option names without the dash; true/false give -x+ / -x-.
rtrace:
  u: false                    # -u-: correlated sampling. rtrace's default -u+ seeds its
                              # random numbers from the clock: no two runs would be equal

# The simulation plan (radpano/plan.py, results/<scene>/plan.json): every other rtrace
# option is set from what the scene contains (mirrors -> -dr, rough specular -> -ss/-st,
# specular chains -> -lr, large sources -> -ds, enclosure reflectance -> the
# interreflection method, -ab, -lw), switched off where the scene lacks the effect, or
# taken from `base`. `mode: off` uses base as is.
plan:
  mode: auto
  target_accuracy: 0.01       # interreflected light left out: at most this fraction
                              # (deep -ab: least n with rho^(n+1) <= this)
  max_bounces: 64             # the deepest -ab the plan traces (deeper needs are capped
                              # and the reason says how much light is then left out)
  # A global photon map (mkpmap, rules/pmap.smk) holds every bounce and rtrace gathers it
  # once (-ab 1 -ap): chosen when the target needs more than min_bounces, every source is
  # local (light, spotlight, IES) and specular reflection is at most max_specular of the
  # enclosure's. photons = photons_per_m2 x the enclosure's area (within min/max), so a
  # density estimate of `bandwidth` photons spans the same radius in every scene
  # (sqrt(bandwidth / (pi photons_per_m2)): 2.0 cm; the office's 4.1 M photons are within
  # 0.6 % of path tracing at its reference points, 1 M photons ~1 % short).
  photon_map:
    use: auto                 # auto | off (always deep -ab)
    min_bounces: 4
    max_specular: 0.2
    photons_per_m2: 40000
    bandwidth: 50
    min_photons: 100000
    max_photons: 20000000
    predistribution: 0.02     # mkpmap -apD (its default 0.25 overflows in the office)
    port_gather_ad: 4096      # -ad at least this when daylight comes through photon ports
  base:                       # fast default quality; paper.yaml has the paper's
    dt: 0.05
    dj: 0
    ds: 0.15
    dc: 0.75
    dr: 3
    dp: 512
    st: 0.15
    ab: 2
    aa: 0.15
    ar: 256
    ad: 1024
    as: 512
    lr: 8
    lw: 0.005

# One global luminaire flux factor fitted by least squares to the measured points
# ("calibrated in situ", as the paper did). Traced with the rtrace options above, from the
# viewpoint toward each point, averaged over `samples` independent traces each.
calibration:
  enabled: true
  samples: 8

# Stage V: the workflow fails when a stage's RMSE against the measured luminances is larger.
# Stage V, two checks: the model (the luminances traced at the points against the
# measured ones: RMSE at most max_rmse) and each stage's picture (each point's pixel
# against the luminance traced over that stage's footprint round it: the pixel's jitter
# box and filter, footprint_samples rays; within footprint_floor of it, or within
# footprint_sigmas standard errors of the footprint's own spread, or for a one-ray pixel
# within the footprint's range). A scene without points gets sample directions
# (sample_grid azimuths x altitudes), kept where the widest footprint is flat to
# sample_flatness.
validation:
  max_rmse: 25.0              # cd/m²; the paper reached 15.65
  stage_spread: 0.15          # pixel / footprint across A-F within this, where all are flat
  footprint_floor: 0.03
  footprint_sigmas: 4
  footprint_samples: 64
  sample_grid: [12, 5]
  sample_flatness: 0.1

# What accuracy costs in time (rules/sweep.smk, rules/accuracy.smk; targets sweep, accuracy,
# lighting, report_inputs — none is part of `all`).
# Sweep: Gaussian radius x oversampling factor x jitter. One render per (factor, jitter):
# jittered "os<N>", pixel centres "pc<N>" (A at 1x); a radius only re-filters.
sweep:
  radii: [0.5, 0.55, 0.6]     # output pixels
  factors: [1, 2, 3]
  jitter: [true, false]
  F_thresholds: [4, 8, 16, 32]  # stage F's criterion threshold (PU21 units by default)
accuracy:
  # the converged picture: the same overture, jittered at this factor, box-reduced (the
  # mean of each output pixel's reference_factor² samples)
  reference_factor: 6
  edge_fraction: 0.1          # edge pixels: this top fraction of the reference's gradient
  # study areas (Figure 8): [x0, y0, x1, y1] as fractions of the over-under picture
  # (left eye: y < 0.5); a1 vertical lines, a2-a4 diagonals and curves
  study_areas:
    a1: [0.68, 0.17, 0.76, 0.25]   # bookshelf side: vertical edges
    a2: [0.35, 0.29, 0.43, 0.37]   # desk corner: diagonal
    a3: [0.38, 0.01, 0.46, 0.09]   # luminaire outline: a curve in equirect
    a4: [0.10, 0.39, 0.18, 0.47]   # cabinet and floor line: curve
  zoom: 16                    # 1600 % nearest neighbour
  # Lighting (rules/lighting.smk): settings around the plan's own options, each a fresh
  # ambient cache tracing the reference points and a coarse grid of directions, compared
  # with `converged`: deep -ab rows (no photon map; -lr and -lw follow -ab), the plan's
  # method with -ad or -aa changed, photon maps of photons x bandwidths, the paper's
  # options. `converged` is the plan's method at high quality (a photon map of `photons`,
  # or deep -ab `ab` where the plan has none), checked by an independent method, `check`:
  # path tracing (deep -ab without the ambient cache, -aa 0, -ad samples per point, no
  # photon map); the study fails when they differ by more than `agreement` (the points'
  # relative RMS, the grid's bias).
  ab: [1, 2, 3, 4, 6, 8, 16]
  ad: [256, 512, 2048]
  aa: [0.3, 0.2, 0.1]
  photons: [250000, 1000000, 4000000]
  bandwidths: [25, 50, 200]
  paper: {ab: 3, aa: 0.1, ad: 4096, as: 2048, ar: 512, lr: 8, lw: 0.005}
  converged: {photons: 16000000, bandwidth: 50, ab: 40, aa: 0.1, ad: 2048, as: 1024,
              ar: 512}
  check: {ab: 40, ad: 4096, agreement: 0.01}
  # the photon map's own noise (target accuracy, rules/lighting.smk lighting_noise): a
  # second photon map of this mkpmap seed; the flat part: this fraction of the pixels with
  # the reference's smallest log gradient
  noise: {seed: 7, flat_fraction: 0.5}
  point_samples: 4            # rays per reference point (a 0.5° spot)
  grid: [12, 5]               # azimuths x altitudes (-60 .. 60°) seen from the viewpoint
