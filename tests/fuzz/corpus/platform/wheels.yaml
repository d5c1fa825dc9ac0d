%YAML:1.0
---
wheel_radius: 0.03
half_base: 0.2
gear_ratio: 2.5
encoder_counts_per_rev: 11520
encoder_bits: 0
wheels:
  - { x: 0.1, y: 0.1, drive_angle: 0.0, roller_angle: -0.785398, radius: 0.03 }
  - { x: 0.1, y: -0.1, drive_angle: 3.141593, roller_angle: 0.785398 }
  - { x: -0.1, y: 0.1, drive_angle: 0.0, roller_angle: 0.785398, radius: 0.031 }
  - { x: -0.1, y: -0.1, drive_angle: 3.141593, roller_angle: -0.785398, radius: 0.029 }
