name: hard/mirror_box
description: A 3 m cube whose walls x = 0 and x = 3 are facing mirrors (an endless corridor of virtual sources, cut by -dr), a tilted mirror on the floor, one ceiling panel
files: [materials.rad, room.rad]
luminaire:
  ies: luminaire.ies
  cct_k: 3961
  positions: [[1.5, 1.5, 2.995]]
viewpoint: [1.5, 1.2, 1.2]
points: points.csv
