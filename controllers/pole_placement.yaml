# Paper section 4.1: linear state feedback, closed-loop poles spread evenly in [0, 0.2].
# The poles leave the eigenvectors free. `auto` takes, when rank B < 8 (constant torques:
# 6 controls), the ones with the least expected control effort over starts perturbed in
# proportion to x* (the paper's 5 % start), and python-control's `place` when the controls
# reach all 8 directions (the piecewise-constant gaits). controllers/pole_placement.py says
# why; pole_placement_robust.yaml always takes `place`.
format: hybridkit.controller/1
class: PolePlacement
params:
  radius: 0.2
  eigenvectors: auto
