%YAML:1.0
---
wheel_radius: 1.0000000000000001e-01
half_base: 2.5000000000000000e-01
gear_ratio: 20.
encoder_counts_per_rev: 2000.
encoder_bits: 16
led_positions: !!opencv-matrix
   rows: 3
   cols: 2
   dt: d
   data: [ 2.2000000000000000e-01, 0., -8.0000000000000002e-02,
       1.4000000000000001e-01, -1.2000000000000000e-01,
       -1.2000000000000000e-01 ]
led_height: 5.9999999999999998e-01
