# Held out (no method was tuned on it): an interchange whose overpass is 8 m up on a 40 m deck
# (ramps of 50 m), more trees and buildings, the sensor 1.9 m up. tools/accuracy.sh writes its
# scene as text glTF with its .bin (`zenea scene generate --scenario`) and simulates that file.
name: interchange_high
seed: 53
scene:
  generator: interchange
  interchange:
    deck_height_m: 8
    ramp_length_m: 50
    deck_length_m: 40
    tree_count: 35
    building_count: 10
route:
  source: default
run:
  laps: 1
  capture: continuous
mount:
  height_m: 1.9
outputs:
  occupancy_resolution_m: 0.2
