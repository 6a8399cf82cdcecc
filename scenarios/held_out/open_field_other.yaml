# Held out (no method was tuned on it): another open field (5 trees, 2 bales, 6 posts), the
# sensor 1.8 m up. tools/accuracy.sh writes its scene as glTF (`zenea scene generate
# --scenario`) and simulates that file.
name: open_field_other
seed: 47
scene:
  generator: open_field
  open_field:
    tree_count: 5
    bale_count: 2
    post_count: 6
route:
  source: default
run:
  laps: 1
  capture: continuous
mount:
  height_m: 1.8
outputs:
  occupancy_resolution_m: 0.2
