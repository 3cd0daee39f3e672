# A five-link walker with a torso in RABBIT's parameters (urdf/five_link_walker.urdf), walking
# on level ground with an instantaneous double support, one mode per step:
#   stance: the stance foot pinned, four motors (both hips between torso and thigh, both
#   knees) with piecewise-constant torques
#   -> touchdown: the swing foot lands ahead of the stance foot (plastic impact), legs
#   relabelled (the torso keeps its angle).
# The gait (gaits/five_link_walker.json, bash gaits/make_gaits.sh five-link) is the problem
# declared under gait: below, from a guess (hybridkit gait guess) and with the swing foot held
# 2 cm clear of the ground (--clearance-of stance:foot_2=0.02: the touchdown guard's ahead_of
# lets crossings behind the stance foot pass, so the NLP holds the clearance instead).
format: hybridkit.graph/1
name: five_link_walker
robot: ../urdf/five_link_walker.urdf   # relative to this file
gravity: 9.81
terrain:
  slope_deg: 0.0

# Poincare section: just after touchdown, legs relabelled, stance foot at the origin, the
# swing foot (the old stance foot) on the ground behind it. x = [torso, hip_1, knee_1, hip_2,
# knee_2] and their rates.
section:
  mode: stance
  coordinates: [torso, hip_1, knee_1, hip_2, knee_2]
  anchor: foot_1

gait:
  speed: 0.7                           # m/s, horizontal centre-of-mass velocity at the section
  clearance: 0.02                      # m, the swing foot's margin (ramped at lift-off and landing)
  joint_bounds:
    stance: {torso: [-0.2, 0.2]}       # rad, the torso within 0.2 rad of upright all step
  stop_margin: 0.05                    # rad, the knees at least this far from their stops
  min_step_length: 0.3                 # m
  min_step_duration: 0.35              # s
  max_step_duration: 0.45              # s (a 0.6 s step has max |eig| 717: no DLQR holds it)

controls:
  motors: [hip_1_motor, knee_1_motor, hip_2_motor, knee_2_motor]
  phases:
    - {mode: stance, intervals: 4, dt: 0.1}

modes:
  stance:
    contact: foot_1
    max_duration: 1.5
    min_height: {hip: 0.55, head: 0.8}
    transitions:
      - guard: {type: touchdown, frame: foot_2, ahead_of: foot_1, min_ahead: 0.05}
        resets:
          - {type: plastic_impact, frame: foot_2}
          - {type: relabel, swap: [[hip_1, hip_2], [knee_1, knee_2]]}
        target: stance
