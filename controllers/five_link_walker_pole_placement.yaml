# Pole placement for the open-loop five-link walker (gaits/five_link_walker.json, 16 controls:
# 4 torque intervals x 4 motors): the three unstable modes (209.5, 11.17, 4.55) moved to 0.5,
# 0.3 and 0.2, the stable ones left near their open-loop values (0.4295, 0.1531, 0.0224,
# 0.0054; the complex pair -4.8e-5 +- 0.263j at +-0.2628, as poles are real; 0 for the
# structural mode, which is uncontrollable and left), least-effort eigenvectors with a state
# weight (Q = 1e4 I beside R = I, as DLQR's Q / R = 1e4). |K| 155 (2-norm; gain_norm 178),
# first correction from +-5 % at most 0.68 N m off u* (DLQR 0.76; max |u| 34 N m, every step
# within the 150 N m motors). On the full model it settles from x* (1 + 5 %) and x* (1 - 5 %)
# in 4 steps each, from +-2 % in 2, from +7 % in 5; it falls from -7 % and from +-10 % (DLQR,
# controllers/five_link_walker_dlqr.yaml, settles from +-10 %). state_weight 1e3, 3e3 and
# 3e4 settle from +-5 % too (4 / 5, 4 / 4, 5 / 6), 1e5 does not.
# What failed, all from +-5 %: least effort with no state weight (radius 0.2, and 0.2-0.9
# in earlier sessions; these poles; 1 / lambda for the unstable ones; DLQR's closed-loop
# poles; |K| 121-123, the first correction only 0.6 N m) diverges or falls: its nearly
# defective eigenvectors give the closed loop a norm of 27 on the controllable subspace
# (DLQR 1.9, this spec 1.5), so the linear model itself predicts a first-step error of
# 0.27, twice the start's 0.135.
# python-control's place (robust) at these poles needs |K| 2.5e4-4.5e4 and a first correction
# of 28-61 N m (DLQR: 0.76) and falls in the first or second step. state_weight 100 settles
# +5 % but diverges from -5 %; 1e5 and 1e6 (|K| 190-750) diverge or fall from both.
format: hybridkit.controller/1
class: PolePlacement
params:
  poles: [0.5, 0.3, 0.2, 0.4295, 0.2628, -0.2628, 0.1531, 0.0224, 0.0054, 0.0]
  eigenvectors: least_effort
  state_weight: 10000
