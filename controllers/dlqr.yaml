# Discrete LQR (paper eq. 27): Q on the section state (rad, rad/s), R on the torques (N m).
format: hybridkit.controller/1
class: DLQR
params:
  Q: [1, 1, 1, 1, 0.01, 0.01, 0.01, 0.01]
  R: 1.0e-5
