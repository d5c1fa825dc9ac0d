%YAML:1.0
---
# The OptiOdom authors' calibration of this robot (SOURCE.md): wheel radii = D_i / 2,
# half_base = (L1 + L2) / 2 = 0.423118 / 2. Apply with: omniloc replay RUN --calib authors-calib.yaml
wheel_radii: [ 0.033454, 0.033528, 0.033604, 0.0340815 ]
half_base: 0.211559
