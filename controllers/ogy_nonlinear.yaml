# Generalised OGY, nonlinear law (eq. 33) with the same manifold rule as ogy_linear.yaml.
format: hybridkit.controller/1
class: NonlinearOGY
params:
  radius: 0.2
  candidates: 9
  select: median_gain
  seed: 0
