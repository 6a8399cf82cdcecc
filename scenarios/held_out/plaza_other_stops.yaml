# Held out (not used to tune the paper-rotation variants, docs/mapping.md): another plaza (its
# own seed, 140 m x 50 m), stop-and-go every 2.2 m, the head tilted 10 deg towards azimuth 45 deg.
name: plaza_other_stops
seed: 77
scene:
  generator: plaza
  plaza:
    length_m: 140
    width_m: 50
route:
  source: default
  max_speed_mps: 2.0
  stop_and_go:
    spacing_m: 2.2
    dwell_s: 0.2
run:
  capture: acquisitions
mount:
  height_m: 1.9
  tilt_deg: 10
  tilt_azimuth_deg: 45
sensor:
  calibration: built-in
  rpm: 600
  return_mode: strongest
outputs:
  occupancy_resolution_m: 0.2
