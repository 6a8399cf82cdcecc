# An open field with sparse features (a shed, a few trees, hay bales, posts) and nothing marked
# drivable: the car's ground is found by its geometry. One lap of the dirt track at 5 m/s.
name: open_field
seed: 41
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
