# Pole placement in [0, 0.2] with python-control's `place` (Tits-Yang: eigenvectors as
# orthogonal as possible). Kept to compare with the least-effort rule of pole_placement.yaml:
# on gaits/running_level_basin10.json this gain is 12 times larger (|K| 21 201 against
# 1 788) and the run diverges from 0.5 %, where least effort settles from 10 %.
format: hybridkit.controller/1
class: PolePlacement
params:
  radius: 0.2
  eigenvectors: robust
