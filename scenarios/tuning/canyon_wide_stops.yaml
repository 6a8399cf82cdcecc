# A tuning case of the odometry across stop-and-go gaps (tests/scenario/pipeline_test.cpp,
# OdometryStopAndGo): a street canyon of its own seed, stops 4 m apart (farther than the gap's
# 2 m coarse search), the head tilted; along the street the geometry leaves the translation
# nearly free.
name: canyon_wide_stops
seed: 23
scene:
  generator: street_canyon
route:
  source: default
  max_speed_mps: 2.0
  stop_and_go:
    spacing_m: 4.0
    dwell_s: 0.2
run:
  capture: acquisitions
mount:
  height_m: 1.8
  tilt_deg: 5
  tilt_azimuth_deg: 120
outputs:
  occupancy_resolution_m: 0.2
