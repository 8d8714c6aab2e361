name: hard/small_lamps
description: Four lamps far smaller than a pixel at the test sizes (a sphere of 1 cm radius, a 2 x 2 cm square, a ring of 1.5 cm radius, a 4 cm tube) of 1.79e6 cd/m2 on the far wall of a grey room lit by a dim ceiling panel; the lamps' light, not the room's, is most of the vertical illuminance ahead
files: [materials.rad, room.rad, lamps.rad]
viewpoint: [1.0, 2.0, 1.5]
