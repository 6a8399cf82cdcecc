# Held out (no method was tuned on it): a 400 m tunnel, 7 m high, its centre line dashed in
# 4.5 m dashes and gaps, 1.2 m walkways and 30 m approaches, the sensor 1.8 m up.
# tools/accuracy.sh writes its scene as glTF (`zenea scene generate --scenario`) and simulates
# that file.
name: tunnel_dashed_other
seed: 37
scene:
  generator: tunnel
  tunnel:
    length_m: 400
    height_m: 7
    walkway_width_m: 1.2
    approach_m: 30
    centre_dash_m: 4.5
route:
  source: default
run:
  capture: continuous
mount:
  height_m: 1.8
outputs:
  occupancy_resolution_m: 0.2
