%YAML:1.0
---
wheel_radius: 0.1
half_base: 0.25
gear_ratio: 1
encoder_counts_per_rev: 2048
encoder_bits: 16
led_positions: !!opencv-matrix
  rows: 3
  cols: 2
  dt: d
  data: [ 0.20, 0.00, -0.10, 0.12, -0.10, -0.16 ]
led_height: 0.60
