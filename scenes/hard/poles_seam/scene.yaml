name: hard/poles_seam
description: Geometry on the panorama's singular lines - 1 cm poles exactly on the 360-degree seam (-X) and either side of it, a ceiling lamp and a rod exactly at the zenith, a disc at the nadir
files: [materials.rad, room.rad]
luminaire:
  ies: luminaire.ies
  cct_k: 3961
  positions: [[2.0, 1.5, 2.995]]
viewpoint: [2.0, 1.5, 1.2]
points: points.csv
