# Generalised OGY, linear law (eq. 30): closed-loop spectral radius 0.2; among 9 manifolds
# with that radius, take the one of median gain norm.
format: hybridkit.controller/1
class: LinearOGY
params:
  radius: 0.2
  candidates: 9
  select: median_gain
  seed: 0
