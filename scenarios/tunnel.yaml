# A 300 m tunnel, the same all along its length: registration is unconstrained along the axis
# inside. Through it in the right-hand lane at 5 m/s; the sensor level at KITTI's 1.73 m.
name: tunnel
seed: 31
scene:
  generator: tunnel
route:
  source: default
run:
  capture: continuous
mount:
  height_m: 1.73
outputs:
  occupancy_resolution_m: 0.2
