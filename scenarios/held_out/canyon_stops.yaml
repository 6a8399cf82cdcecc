# Held out (not used to tune the paper-rotation variants, docs/mapping.md): the street canyon,
# stop-and-go every 2.5 m, level mount.
name: canyon_stops
seed: 11
scene:
  generator: street_canyon
route:
  source: default
  max_speed_mps: 2.0
  stop_and_go:
    spacing_m: 2.5
    dwell_s: 0.2
run:
  capture: acquisitions
mount:
  height_m: 1.73
outputs:
  occupancy_resolution_m: 0.2
