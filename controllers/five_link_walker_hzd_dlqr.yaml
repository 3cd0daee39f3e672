# DLQR on the HZD five-link walker's step-to-step controls (gaits/five_link_walker_hzd.yaml):
# once a step it offsets the swing leg's last two Bezier coefficients of hip_2 and knee_2 (and
# the constant torques added to the law, which the law mostly takes up) from the section
# state, an event-based update of the virtual constraints. Q = 1 on every section coordinate
# (rad, rad/s), R = 0.01 (rad and N m alike): from x* (1 +- 5 %) it settles in 2-3 steps and
# from x* (1 +- 10 %) in 3, where the law alone takes 8 and 10 (docs/control_laws.md).
format: hybridkit.controller/1
class: DLQR
params:
  Q: [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
  R: 1.0e-2
