name: office
description: The paper's test office (VR scene 4.1 x 3.1 x 3.0 m), Table 1 materials, two 0.6 x 0.6 m LED panels at 3961 K, seated viewpoint at the desk facing +X
files: [materials.rad, room.rad, furniture.rad, computer.rad, details.rad]
luminaire:
  ies: luminaire.ies
  cct_k: 3961
  positions: [[1.025, 1.55, 2.995], [3.075, 1.55, 2.995]]
viewpoint: [2.75, 1.55, 1.2]
points: points.csv
