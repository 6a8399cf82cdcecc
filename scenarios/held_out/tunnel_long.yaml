# Held out (no method was tuned on it): a 450 m tunnel, 6.5 m high with 1.5 m walkways and 40 m
# approaches, the sensor 1.9 m up. tools/accuracy.sh writes its scene as COLLADA (`zenea scene
# generate --scenario`) and simulates that file.
name: tunnel_long
seed: 33
scene:
  generator: tunnel
  tunnel:
    length_m: 450
    height_m: 6.5
    walkway_width_m: 1.5
    approach_m: 40
route:
  source: default
run:
  capture: continuous
mount:
  height_m: 1.9
outputs:
  occupancy_resolution_m: 0.2
