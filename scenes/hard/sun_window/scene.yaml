name: hard/sun_window
description: The sun (a 0.533 deg source of 1e9 cd/m2) seen from the viewpoint through a glass pane in a dim room lit by one panel at a tenth of the office's output
files: [materials.rad, room.rad, sun.rad]
luminaire:
  ies: luminaire.ies
  cct_k: 4000
  positions: [[1.0, 1.5, 2.995]]
viewpoint: [2.0, 1.5, 1.2]
points: points.csv
