# The hopper of tests/data/hopper.urdf: stance (foot pinned) -> lift-off -> flight ->
# touchdown (plastic impact). Used to draw a prismatic leg (tests/test_figures.py, test_viz.py).
format: hybridkit.graph/1
name: hopper
robot: hopper.urdf
gravity: 9.81
section: {mode: stance, coordinates: [hip, leg], anchor: foot}
controls:
  motors: [hip_motor, leg_motor]
  phases: [{mode: stance, intervals: 1, dt: null}, {mode: flight, intervals: 1, dt: null}]
modes:
  stance:
    contact: foot
    max_duration: 1.0
    transitions:
      - guard: {type: contact_release}
        target: flight
  flight:
    contact: null
    max_duration: 1.0
    min_height: {body: 0.05}
    transitions:
      - guard: {type: touchdown, frame: foot}
        resets: [{type: plastic_impact, frame: foot}]
        target: stance
