# The gesture evaluators where_gestures runs by default (where_pkg.gestures.registry). Each key
# is the gesture name on /where/gestures; `type` (default: the key) is a built-in name, an
# entry point of the group where_pkg.gestures, or a dotted path package.module:Class.
# Places are psn metres of the paper layout (config/paper.yaml).
evaluators:
  raise_hand:                 # a hand above the top of the head
    margin: 0.05              # metres above the head
    hold: 0.3                 # seconds the hand stays up before the event
  wave:                       # a hand above the shoulder swinging side to side
    window: 1.5               # seconds looked back
    min_reversals: 2
    amplitude: 0.1            # metres peak to peak
  dwell:                      # standing still in the middle of the room, where all four
    type: dwell               # units overlap
    zone: {polygon: [[2.0, -0.75], [3.0, -0.75], [3.0, 0.75], [2.0, 0.75]]}
    seconds: 3.0
    max_speed: 0.25           # m/s
  approach:                   # walking towards unit id1
    target: id1               # a sensor id of the layout, or [x, y]
    min_speed: 0.3            # m/s closing speed
    window: 1.2               # seconds the walk towards it is judged over
