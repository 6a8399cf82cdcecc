# For tuning (the odometry's first registration, before any velocity is known): the shipped open
# field's generator with another seed. Its car stands for its first second where nothing holds
# the horizontal position (tests/scenario/pipeline_test.cpp, OdometryOpenField).
name: open_field_seed108
seed: 108
scene:
  generator: open_field
route:
  source: default
run:
  laps: 1
  capture: continuous
mount:
  height_m: 1.73
outputs:
  occupancy_resolution_m: 0.2
