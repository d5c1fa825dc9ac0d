%YAML:1.0
 %YAML:1.0
  - a
 x: -0.1
