%YAML:1.0
---
ùß[ 0.1
half_base: 0.3
