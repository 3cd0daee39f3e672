# Pole placement in [0, 0.2] with python-control's `place` (Tits-Yang: eigenvectors as
# orthogonal as possible). Kept to compare with the least-effort rule of pole_placement.yaml:
# on gaits/running_level.json this gain is 12 times larger and the robot falls from 5 %.
format: hybridkit.controller/1
class: PolePlacement
params:
  radius: 0.2
  eigenvectors: robust
