name: hard/black_room
description: An almost black room (reflectance 0.02) with one panel at 1e-4 of the office's output, luminances of 1e-5 to 0.3 cd/m2 (scotopic)
files: [materials.rad, room.rad]
luminaire:
  ies: luminaire.ies
  cct_k: 2700
  positions: [[2.0, 1.5, 2.995]]
viewpoint: [2.0, 1.5, 1.2]
points: points.csv
