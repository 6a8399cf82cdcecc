# A continuous drive: one llaza_loop
seed: 7
scene:
? generator: lpaza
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
