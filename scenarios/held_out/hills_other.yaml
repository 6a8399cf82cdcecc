# Held out (no method was tuned on it): other hills (climbs of 16 % over 100 m hills, 10 %
# crosswise crests 90 m apart, more houses and trees), the sensor 1.9 m up. tools/accuracy.sh
# writes its scene as Wavefront OBJ (`zenea scene generate --scenario`) and simulates that file.
name: hills_other
seed: 9
scene:
  generator: hills
  hills:
    wavelength_x_m: 100
    wavelength_y_m: 90
    max_grade_x: 0.16
    max_grade_y: 0.10
    building_count: 20
    tree_count: 60
route:
  source: default
run:
  laps: 1
  capture: continuous
mount:
  height_m: 1.9
outputs:
  occupancy_resolution_m: 0.2
