# For tuning (the odometry's intensity search along a free axis): the shipped tunnel with its
# centre line dashed in 3 m dashes and 3 m gaps, the only texture along the axis inside.
name: tunnel_dashed
seed: 31
scene:
  generator: tunnel
  tunnel:
    centre_dash_m: 3
route:
  source: default
run:
  capture: continuous
mount:
  height_m: 1.73
outputs:
  occupancy_resolution_m: 0.2
