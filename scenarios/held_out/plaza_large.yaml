# Held out (no method was tuned on it): a larger and busier plaza (140 m x 90 m, 80 trees, 16
# pedestrians, nine bays in ten taken), one lap at 6 m/s, the sensor 2.0 m up. tools/accuracy.sh
# writes its scene as COLLADA (`zenea scene generate --scenario`) and simulates that file.
name: plaza_large
seed: 71
scene:
  generator: plaza
  plaza:
    length_m: 140
    width_m: 90
    tree_count: 80
    pedestrian_count: 16
    parked_car_share: 0.9
route:
  source: default
  max_speed_mps: 6.0
run:
  laps: 1
  capture: continuous
mount:
  height_m: 2.0
outputs:
  occupancy_resolution_m: 0.2
