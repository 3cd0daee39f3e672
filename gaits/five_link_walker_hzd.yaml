# The five-link walker (urdf/five_link_walker.urdf, RABBIT's parameters) under hybrid zero
# dynamics control, RABBIT's own (Westervelt, Grizzle et al. 2007; issue 30): in stance the
# four motors hold virtual constraints, each motor's coordinate a Bezier polynomial of degree 8
# in the stance leg's absolute angle theta = hip_1 + knee_1 / 2, by input-output linearisation
# (y_ddot = -400 y - 40 y_dot in the constrained dynamics). The references are fitted to the
# open-loop gait's own step (gaits/five_link_walker.json) by
#   python scripts/fit_virtual_constraints.py gaits/five_link_walker.json --mode stance \
#     --phase hip_1=1 --phase knee_1=0.5 --degree 8 --kp 400 --kd 40 \
#     --control hip_2_motor=7,8 --control knee_2_motor=7,8
# (tests/test_virtual_constraints.py re-runs it against the block below). The step-to-step
# controls u are constant torques added to the law's over the stance (4), then offsets of the
# swing leg's last two Bezier coefficients of hip_2 and knee_2 (4, rad: event-based updates of
# where the swing leg lands). The gait (gaits/five_link_walker_hzd.json, bash
# gaits/make_gaits.sh five-link-hzd) is a fixed point of the map with the law in the loop,
# found by Newton's method (gait solve --newton); it is stable with no step-to-step controller (max |eig| < 1), and
# controllers/five_link_walker_hzd_dlqr.yaml updates the references to settle faster.
format: hybridkit.graph/1
name: five_link_walker_hzd
robot: ../urdf/five_link_walker.urdf   # relative to this file
gravity: 9.81
terrain:
  slope_deg: 0.0

# Poincare section: just after touchdown, legs relabelled, as gaits/five_link_walker.yaml.
section:
  mode: stance
  coordinates: [torso, hip_1, knee_1, hip_2, knee_2]
  anchor: foot_1

gait:
  speed: 0.7                           # m/s (--newton holds the periodicity and it)

controls:
  motors: [hip_1_motor, knee_1_motor, hip_2_motor, knee_2_motor]
  phases:
    - {mode: stance, intervals: 1}

modes:
  stance:
    contact: foot_1
    max_duration: 1.5
    min_height: {hip: 0.55, head: 0.8}
    law:
      type: virtual_constraints
      phase:
        coordinates: {hip_1: 1.0, knee_1: 0.5}
        start: 0.191492
        end: -0.197297
      kp: 400.0
      kd: 40.0
      outputs:
        hip_1_motor:
          bezier: [0.400899, 0.365191, 0.501349, -0.148022, 0.712921, -0.191468, 0.099081,
            -0.006678, 0.000198]
        knee_1_motor:
          bezier: [-0.237521, -0.234347, -0.583058, 0.456949, -1.315886, 0.423435, -0.215811,
            -0.108181, -0.213096]
        hip_2_motor:
          bezier: [0.000327, 0.025372, 0.130586, 0.191821, 0.529561, 0.389916, 0.487347,
            0.435853, 0.399127]
        knee_2_motor:
          bezier: [-0.216952, -0.279911, -0.810662, -0.156427, -2.306441, -0.265772, -0.880292,
            -0.427179, -0.234435]
      controls:
        hip_2_motor: [7, 8]
        knee_2_motor: [7, 8]
    transitions:
      - guard: {type: touchdown, frame: foot_2, ahead_of: foot_1, min_ahead: 0.05}
        resets:
          - {type: plastic_impact, frame: foot_2}
          - {type: relabel, swap: [[hip_1, hip_2], [knee_1, knee_2]]}
        target: stance
