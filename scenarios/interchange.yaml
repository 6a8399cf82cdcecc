# A two-level interchange: one lap of a loop whose west side climbs a ramp onto an overpass
# 6 m above a through road and comes down the other side; the sensor level at KITTI's 1.73 m.
name: interchange
seed: 51
scene:
  generator: interchange
route:
  source: default
run:
  laps: 1
  capture: continuous
mount:
  height_m: 1.73
outputs:
  occupancy_resolution_m: 0.2
