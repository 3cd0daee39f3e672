# Paper section 4.1: linear state feedback, closed-loop poles spread evenly in [0, 0.2].
format: hybridkit.controller/1
class: PolePlacement
params:
  radius: 0.2
