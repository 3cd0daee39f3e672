# Passive compass-gait walker (Goswami et al. 1996; Drake's compass gait) walking down a slope:
# single support -> heel strike (plastic impact, legs relabelled) -> single support.
# Solve with: hybridkit gait solve gaits/compass_gait.yaml --slope -3.008  (0.0525 rad downhill)
format: hybridkit.graph/1
name: compass_gait
robot: ../urdf/compass_gait.urdf       # relative to this file
gravity: 9.81                          # m/s^2
terrain:
  slope_deg: -3.008                    # signed degrees, < 0 downhill (0.0525 rad)

# Poincare section: just after heel strike, legs relabelled, stance foot at the origin.
# x = [q1, q2, dq1, dq2]: stance and swing leg angles from the downward vertical (foot forward
# positive) and their rates.
section:
  mode: stance
  coordinates: [hip_1, hip_2]
  anchor: foot_1

# Passive: no speed constraint, no clearance margin (the swing foot's height is not limited).
gait:
  speed: null
  clearance: 0.0

controls:
  motors: []                           # no motors: u is empty

modes:
  stance:
    contact: foot_1                    # the stance foot is pinned where it landed
    max_duration: 3.0                  # s without heel strike: the step fails
    # Only the hip is height-limited. The swing foot is not: with straight legs it passes
    # below the terrain near mid-stance (foot scuffing, ignored as is standard).
    min_height: {hip: 0.5}
    transitions:
      # Heel strike: the swing foot reaches the terrain moving down, more than min_ahead (m)
      # ahead of the stance foot. The crossings behind it, or where it passes the stance foot
      # (the scuffing near mid-stance), do not count; Drake's FootCollision witness does the
      # same with max(collision, swing - stance).
      - guard: {type: touchdown, frame: foot_2, ahead_of: foot_1, min_ahead: 0.05}
        resets:
          - {type: plastic_impact, frame: foot_2}
          - {type: relabel, swap: [[hip_1, hip_2]]}
        target: stance
