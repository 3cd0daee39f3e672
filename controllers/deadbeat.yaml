# Pole placement with all eight poles at zero (Table 3's first row).
format: hybridkit.controller/1
class: PolePlacement
params:
  radius: 0.0
