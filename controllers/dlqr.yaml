# Discrete LQR (paper eq. 27): Q on the section state (rad for angles, rad/s for rates), R on
# the torques (N m). On gaits/running_level.json this settles from +-5 % and +-10 % starts on
# the full nonlinear model (20-30 steps), where pole placement in [0, r] does not.
format: hybridkit.controller/1
class: DLQR
params:
  Q: [1, 1, 1, 1, 0.01, 0.01, 0.01, 0.01]
  R: 0.01
