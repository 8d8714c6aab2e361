# radpano default configuration: small and fast (finishes in minutes on 2 cores).
# Every default lives here (or in paper.yaml); rules never hard-code one.
# Validated against config/schema.json at start: a wrong key or value fails, naming it.

scene: office                 # scenes/<scene>/scene.yaml
radiance: pyradiance          # pyradiance (the pinned wheel) | system (rtrace on your PATH)
raygen: cal                   # cal: cnt | rcalc -f view360stereo.cal (Radiance's reference path)

# Output panorama: over-under stereo, left eye on top, each eye width x height/2.
output:
  width: 128
  height: 128

# View geometry (view360stereo.cal's parameters); the neck origin is the scene's viewpoint.
view:
  ipd: 0.06                   # inter-pupillary distance, m
  ex: 0.0                     # neck centre to bridge of the nose, m
  ez: 0.0                     # neck centre to eye height, m

# rtrace options for every render of the stages (fast default quality; paper.yaml has the
# paper's). Keys are rtrace option names without the dash.
rtrace:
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
validation:
  max_rmse: 25.0              # cd/m²; the paper reached 15.65
