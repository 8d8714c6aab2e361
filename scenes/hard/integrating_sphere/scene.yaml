name: hard/integrating_sphere
description: An integrating sphere (radius 2 m, Lambertian reflectance 0.8 inside) lit by one small spherical light off-centre, viewed from the centre; every wall point's luminance is known in closed form (radpano/sphere.py), and points.csv holds that closed form, not measurements
files: [materials.rad, sphere.rad, lamp.rad]
viewpoint: [0.0, 0.0, 0.0]
points: points.csv
