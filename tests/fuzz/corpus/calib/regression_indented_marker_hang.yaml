%YAML:1.0
 ---%YAML:1.0
-ä--
wheel_radii: [ 0.1, 0.1, 0.1 ]
ha
wheel_radii: [ 0.1, 0.1, 0.1 ]
half_bas