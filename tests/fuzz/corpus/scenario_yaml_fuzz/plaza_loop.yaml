# A continuous drive: one lap round the default plaza at 5 m/s (3 m/s in the corners), the sensor level at KITTI's
# 1.73 m. The capture covers the whole drive.
name: plaza_loop
seed: 7
scene:
  generator: plaza
route:
  source: default
  max_speed_mps: 5.0
run:
  laps: 1
  capture: continuous
mount:
  height_m: 1.73
outputs:
  occupancy_resolution_m: 0.2
