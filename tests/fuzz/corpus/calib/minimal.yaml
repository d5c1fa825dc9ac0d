%YAML:1.0
---
wheel_radii: [ 0.1, 0.1, 0.1 ]
half_base: 0.3
