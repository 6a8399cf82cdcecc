scene:
  generator: plaza
mount:
  height_m: 1.73
  tilt_dge: 3.0
