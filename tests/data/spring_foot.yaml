# Stance (the foot pinned) -> lift-off -> flight -> touchdown (plastic impact) for the
# spring-foot regression robot of tests/test_event_location.py.
format: hybridkit.graph/1
name: spring_foot
robot: spring_foot.urdf
gravity: 9.81
section: {mode: stance, coordinates: [leg], anchor: foot}
controls: {motors: []}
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
