# Pole placement on the HZD five-link walker's step-to-step controls (gaits/five_link_walker_hzd.yaml:
# the constant torques added to the law, then the swing leg's last Bezier coefficients of hip_2
# and knee_2), the zero dynamics' mode moved from 0.744 to 0.2 and the outputs' transverse
# modes left near where the law puts them (0.003 and below): |K| 0.11, settles from
# x* (1 +- 5 %) in 4 and 2 steps, from x* (1 +- 10 %) in 4 and 3 (docs/control_laws.md).
# Poles spread evenly in [0, 0.2] (radius: 0.2) move the transverse modes out instead and
# diverge from 5 %; moving them to 0.02-0.1 diverges from 5 % too. The least-effort
# eigenvectors (what the full-model 'auto' screen picks here, in 4.7 s of design instead of
# 36 s): python-control's place (Tits-Yang, 'robust') needs |K| 8.4e3 and diverges from +5 %.
format: hybridkit.controller/1
class: PolePlacement
params:
  poles: [0.2, 0.01, 0.009, 0.008, 0.007, 0.006, 0.005, 0.004, 0.003, 0.002]
  eigenvectors: least_effort
