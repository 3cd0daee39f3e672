# Running gait of the paper's kneed biped (gaits/running.yaml) with event-based updates in the
# stance (issue 30 item 4, docs/control_laws.md): the hip motor servoes the swing thigh's
# absolute angle q3 and the swing knee's motor its knee q4 toward Bezier references in the
# stance leg's angle q1 (HZD's phase variable), fitted to the Table 3 gait's stance, and the
# last two coefficients of each reference are step-to-step controls beside the paper's
# constant torques, so a controller updates the references once a step, as HZD's outer loops
# do. The law block was made by
#   python scripts/fit_virtual_constraints.py gaits/running_level_table3.json --mode stance \
#     --phase hip_1=1 --degree 5 --kp 200 --kd 20 --servo hip_motor=hip_2 \
#     --servo knee_2_motor=knee_2 --control hip_motor=4,5 --control knee_2_motor=4,5
# (largest gap 9.8 mrad: the swing leg's spring oscillation, which the references smooth), and
# its gait, the law's own orbit next to the Table 3 gait's, by `bash gaits/make_gaits.sh
# swing-bezier`. Paper sections 2-3; coordinates and defaults of DESIGN.md 1-2.
format: hybridkit.graph/1
name: running_swing_bezier
robot: ../urdf/kneed_biped.urdf        # relative to this file
gravity: 9.81                          # m/s^2, along -z of the URDF world
terrain:
  slope_deg: 0.0                       # signed degrees, > 0 uphill

# Poincare section: just after touchdown, legs relabelled, stance foot at the origin.
# x = [q1, q2, q3, q4, dq1, dq2, dq3, dq4] = the coordinates below and their rates.
section:
  mode: stance
  coordinates: [hip_1, knee_1, hip_2, knee_2]
  anchor: foot_1

# Defaults of `hybridkit gait solve` (each has a command-line option).
gait:
  speed: 10.0                          # m/s, horizontal centre-of-mass velocity at the section
  clearance: 0.02                      # m, margin on the least heights of min_height frames
  friction: null                       # bound on |T|/N at the stance foot (null: unbounded)

# Controls of one step (paper eq. 22): for each phase in order, for each interval, the motors.
controls:
  motors: [hip_motor, knee_1_motor, knee_2_motor]   # u1 (hip, q3 - q1), u2 (knee q2), u3 (knee q4)
  phases:
    - {mode: stance, intervals: 1, dt: null}
    - {mode: flight, intervals: 1, dt: null}

modes:
  stance:
    law:                               # kp N m/rad, kd N m s/rad; phase s = (q1 - start) / (end - start)
      type: pd
      phase:
        coordinates: {hip_1: 1.0}
        start: 1.060169
        end: -0.129549
      motors:
        hip_motor:
          kp: 200.0
          kd: 20.0
          joint: hip_2
          bezier: [-1.122971, -1.080798, -1.590986, -1.088063, -0.840555, -0.497358]
        knee_2_motor:
          kp: 200.0
          kd: 20.0
          joint: knee_2
          bezier: [-1.001777, -0.4369, 1.252258, 0.577789, 0.117638, -0.457156]
      controls:                        # coefficients (from 0) offset once a step by the controls
        hip_motor: [4, 5]
        knee_2_motor: [4, 5]
    contact: foot_1                    # pinned point contact where the foot lands
    springs:                           # N m/rad; the schedule is by leg label
      hip_spring: 200
      knee_1_spring: 1000              # K_st
      knee_2_spring: 500               # K_sw
    max_duration: 0.6                  # s
    min_height: {hip: 0.3, foot_2: -1.0e-6}   # m above terrain
    transitions:
      - guard: {type: contact_release}           # normal ground reaction reaches zero
        require_height: {foot_2: 0.0}            # swing foot above terrain at take-off
        resets: []
        target: flight
  flight:
    contact: null
    springs:
      hip_spring: 200
      knee_1_spring: 1000
      knee_2_spring: 500
    max_duration: 0.8                  # s: 4 x the longest shipped flight; longer is a fall
    min_height: {hip: 0.3, foot_1: -1.0e-6}
    transitions:
      - guard: {type: touchdown, frame: foot_2}  # swing foot reaches the terrain moving down
        resets:
          - {type: plastic_impact, frame: foot_2}
          - {type: relabel, swap: [[hip_1, hip_2], [knee_1, knee_2]]}
        target: stance
