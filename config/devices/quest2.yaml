# Meta Quest 2 — the paper's headset (its Section "Equipment" and 3.4.3).
name: Meta Quest 2
per_eye_px: [1832, 1920]          # width, height of one eye's display
fov_deg: [104, 98]                # horizontal, vertical
primaries: [0.708, 0.292, 0.170, 0.797, 0.131, 0.046]   # R, G, B (CIE 1931 x, y)
white: [0.3127, 0.3290]           # D65
lmax_cd_m2: 100
gamma: 2.2
max_panorama_px: [5760, 5760]     # the platform's largest recommended panorama
sources:
  - "all figures: the paper (Method 1, Equipment; Results 2.1), which cites Meta's device specifications and creator site"
