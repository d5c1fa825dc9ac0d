%YAML:1.0
 YAML:1.0
  - a
 8: -0dt: f.1
