# The open field's odometry over 20 seeds (each seed its own field: the generator's layout of
# the shed, trees, bales and posts, and the sensor's noise draws), the whole lap: 20 jobs.
#   zenea sweep scenarios/sweeps/open_field_seeds.yaml -o run/open_field_seeds  (docs/sweeps.md)
scenario: ../open_field.yaml
set:
  outputs.ground_truth_format: compact   # 3 MB of truth per second of drive instead of 39
axes:
  seed: [1..20]
methods: [refined]
resources:
  cpus: 1
  memory_mb: 1500
  time_limit_min: 30
slurm:
  max_running: 50
