# Discrete LQR (paper eq. 27) with weights chosen for the running gaits by a grid search on
# the full nonlinear model (python scripts/tune_dlqr.py, docs/results/dlqr_tuning.csv):
# Q = diag(1, 1, 1, 1, q x 4), R = rho I, q in {1, 0.1, 0.01}, rho in {1e-2, 1e-4, 1e-6,
# 1e-7, 1e-8}, scored by the runs that settle from x* (1 +- 5 %) and x* (1 +- 10 %) on
# gaits/running_level_basin10.json and gaits/running_level.json, then by their steps. Best:
# q = 0.1, rho = 0.01, 6 of 8 runs in 165 steps (basin10 gait 28 / 24 from +-5 %, 33 / 20
# from +-10 %; default gait 34 / 26 from +-5 %, both 10 % starts fall); controllers/dlqr.yaml
# (q = 0.01) is next, 6 of 8 in 168. Issue 18's R = 7e-8 settles 2 of 8 here. Table 3's DLQR
# extension column uses this spec (hybridkit.table3.DLQR_SPEC).
format: hybridkit.controller/1
class: DLQR
params:
  Q: [1, 1, 1, 1, 0.1, 0.1, 0.1, 0.1]
  R: 0.01
