%YAML:1.0
---
wheel_radii: [ 0.1001, 0.0999, 0.1002, 0.0998 ]
wheel_radii_sigma: [ 1.0e-05, 1.0e-05, 2.0e-05, 1.0e-05 ]
half_base: 0.2502
half_base_sigma: 1.0e-04
roller_angle_scale: 1.01
roller_angle_scale_sigma: 0.002
camera_time_offset: 0.0375
camera_time_offset_sigma: 0.0002
