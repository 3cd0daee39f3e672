# A user controller (examples/saturated_control.py): DLQR with every torque clipped to the
# motors' 500 N m effort; channels at the limit at u* are weighted by saturated_R.
format: hybridkit.controller/1
class: saturated_control:SaturatedDLQR
params:
  Q: [1, 1, 1, 1, 0.01, 0.01, 0.01, 0.01]
  R: 0.01
  saturated_R: 1.0
  limit: 500
