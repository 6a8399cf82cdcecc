# Held out (no method was tuned on it): a sparser open field (3 trees, 3 bales, 4 posts), the
# sensor 1.9 m up. tools/accuracy.sh writes its scene as Wavefront OBJ (`zenea scene generate
# --scenario`) and simulates that file.
name: open_field_sparse
seed: 43
scene:
  generator: open_field
  open_field:
    tree_count: 3
    bale_count: 3
    post_count: 4
route:
  source: default
run:
  laps: 1
  capture: continuous
mount:
  height_m: 1.9
outputs:
  occupancy_resolution_m: 0.2
