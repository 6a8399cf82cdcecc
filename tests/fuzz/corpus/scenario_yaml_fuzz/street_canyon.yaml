# The second scene: down a narrow street canyon at 4 m/s, level mount at 1.73 m, continuous
# capture, so that no method is tuned to the plaza alone.
name: street_canyon
seed: 11
scene:
  generator: street_canyon
route:
  source: default
  max_speed_mps: 4.0
run:
  capture: continuous
mount:
  height_m: 1.73
outputs:
  occupancy_resolution_m: 0.2
