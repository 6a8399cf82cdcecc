# The seed paper's field test: 133 stop-and-go acquisitions round a Zenea-like plaza, the HDL-64E
# on a tilted mount so that the main plane is at h = 174.5 cm with its normal at 18.82 deg from
# the sensor's z axis, at azimuth 130.7 deg (the paper's example revolution). The capture holds
# only the acquisitions (the car stands still, settled, for each); docs/scenarios.md.
name: paper_zenea
seed: 2012
scene:
  generator: plaza
route:
  source: default
  max_speed_mps: 2.0
  stop_and_go:
    count: 133
    dwell_s: 0.2
run:
  acquisitions: 133
  capture: acquisitions
mount:
  height_m: 1.745
  tilt_deg: 18.82
  tilt_azimuth_deg: 130.7
sensor:
  calibration: built-in
  rpm: 600
  return_mode: strongest
outputs:
  occupancy_resolution_m: 0.2
