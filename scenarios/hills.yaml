# Rolling hills: one lap of a road over grades up to 20 % (houses and trees on the slopes),
# starting from standstill on the steepest climb; the sensor level at KITTI's 1.73 m.
name: hills
seed: 21
scene:
  generator: hills
route:
  source: default
run:
  laps: 1
  capture: continuous
mount:
  height_m: 1.73
outputs:
  occupancy_resolution_m: 0.2
