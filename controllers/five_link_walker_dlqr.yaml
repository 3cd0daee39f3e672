# Discrete LQR (paper eq. 27) for the five-link walker (gaits/five_link_walker.json): Q on
# x = [torso, hip_1, knee_1, hip_2, knee_2] (rad) and their rates (rad/s), R on the 16
# controls (4 intervals x 4 motors, N m). Chosen by python scripts/tune_dlqr.py
# gaits/five_link_walker.json --r-weights 1,1e-2,1e-4,1e-6 --perturbations 0.05,0.1 (rate
# weights 1, 0.1, 0.01; docs/results/dlqr_tuning_five_link_walker.csv): the only pair of the
# grid that settles all four starts. On the full model it brings the gait back from
# x* (1 +- 5 %) in 3 steps and from x* (1 +- 10 %) in 6 / 4 (tests/test_five_link_walker.py;
# docs/robots.md has its basin).
format: hybridkit.controller/1
class: DLQR
params:
  Q: [1, 1, 1, 1, 1, 0.1, 0.1, 0.1, 0.1, 0.1]
  R: 1.0e-4
