# Meta Quest 3. Figures as Meta published them at launch (2023), quoted from memory of its
# public specification pages: they could not be re-checked from this workplace (no web
# access) and none was measured here. Check them against your unit before a study.
name: Meta Quest 3
per_eye_px: [2064, 2208]
fov_deg: [110, 96]
primaries: [0.640, 0.330, 0.300, 0.600, 0.150, 0.060]   # Rec. 709 / sRGB
white: [0.3127, 0.3290]
lmax_cd_m2: 100
gamma: 2.2
max_panorama_px: [5760, 5760]
sources:
  - "resolution and field of view: Meta Quest 3 technical specifications (meta.com, 2023)"
  - "primaries: assumed Rec. 709 (sRGB); Meta documents a default colour space per headset for apps: check it for yours"
  - "luminance: no official figure; 100 cd/m2 assumed like the Quest 2 (reviews measure about 90-100); change it when you measure yours"
  - "panorama maximum: Meta's 360 media guidance (5760 x 5760 stereo), as for the Quest 2"
