name: hard/black_room
description: An almost black room (reflectance 0.02) lit by one dim ceiling panel (a plain Radiance light of 0.3 cd/m2, no IES file, no luminaire entry), luminances of 1e-5 to 0.3 cd/m2 (scotopic)
files: [materials.rad, room.rad, lamp.rad]
viewpoint: [2.0, 1.5, 1.2]
points: points.csv
