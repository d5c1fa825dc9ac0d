%YAML:1.0
---
half_base: 0.3
...
wheel_radii: [ 0.1, 0.1, 0.1 ]
