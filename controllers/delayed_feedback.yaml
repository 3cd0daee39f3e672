# Discrete time-delayed feedback u(k) = u* + K (x(k) - x(k-1)); K minimises the spectral
# radius of the delayed closed loop. Ushio: impossible with an odd number of real eig > 1.
format: hybridkit.controller/1
class: DelayedFeedback
params:
  starts: 4
  seed: 0
