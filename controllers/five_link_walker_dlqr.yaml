# Discrete LQR (paper eq. 27) for the five-link walker (gaits/five_link_walker.json): Q on
# x = [torso, hip_1, knee_1, hip_2, knee_2] (rad) and their rates (rad/s), R on the 16
# controls (4 intervals x 4 motors, N m). Chosen by python scripts/tune_dlqr.py (rate weights
# 1, 0.1, 0.01 x R 1 ... 1e-6, from x* (1 +- 5 %)); on the full model it brings the gait back
# from +5 % and -5 % (tests/test_five_link_walker_gait.py; docs/robots.md has its basin).
format: hybridkit.controller/1
class: DLQR
params:
  Q: [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
  R: 0.01
