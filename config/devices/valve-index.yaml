# Valve Index. Figures as Valve published them (2019), quoted from memory of its public
# specification pages: they could not be re-checked from this workplace (no web access)
# and none was measured here. Check them against your unit before a study.
name: Valve Index
per_eye_px: [1440, 1600]
fov_deg: [108, 104]
primaries: [0.640, 0.330, 0.300, 0.600, 0.150, 0.060]   # sRGB (LCD, factory calibrated to sRGB)
white: [0.3127, 0.3290]
lmax_cd_m2: 100
gamma: 2.2
max_panorama_px: [8192, 8192]
sources:
  - "resolution: Valve Index headset specifications (valvesoftware.com, 2019)"
  - "field of view: Valve states about 130 degrees diagonal; 108 x 104 is the commonly measured horizontal x vertical"
  - "primaries: sRGB, as SteamVR assumes; luminance: no official figure, 100 cd/m2 assumed"
  - "panorama maximum: 8192 (typical GPU texture limit for SteamVR skyboxes)"
