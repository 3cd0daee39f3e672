# A five-link walker with a torso in RABBIT's parameters (urdf/five_link_walker.urdf), walking
# on level ground with an instantaneous double support, one mode per step:
#   stance: the stance foot pinned, four motors (both hips between torso and thigh, both
#   knees) with piecewise-constant torques
#   -> touchdown: the swing foot lands ahead of the stance foot (plastic impact), legs
#   relabelled (the torso keeps its angle).
# No gait ships yet (issue 29): a cold start at these settings finds a 0.05 m, 0.064 s
# shuffle (COT 0.77, max |eig| 11.5); with the step held at 0.3 m (min_ahead) and a 0.4 s
# stance, 150 s of IPOPT do not reach a periodic step.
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
