# Discrete LQR (paper eq. 27): Q on the section state (rad for angles, rad/s for rates), R on
# the torques (N m). On the full nonlinear model it brings gaits/running_level.json back
# from +-5 % (39 / 30 steps) and gaits/running_level_basin10.json from +-5 % and +-10 %
# (20-30 steps); docs/results/robustness_vs_cot.csv has the other gaits.
format: hybridkit.controller/1
class: DLQR
params:
  Q: [1, 1, 1, 1, 0.01, 0.01, 0.01, 0.01]
  R: 0.01
