# The held-out stop-and-go street canyon over 10 seeds (each seed its own canyon and noise
# draws): the odometry across its gaps and the regional ground model's plane. 10 jobs.
#   zenea sweep scenarios/sweeps/canyon_stops_seeds.yaml -o run/canyon_stops_seeds  (docs/sweeps.md)
scenario: ../held_out/canyon_stops.yaml
set:
  outputs.ground_truth_format: compact   # 3 MB of truth per second of drive instead of 39
axes:
  seed: [1..10]
methods: [refined]
resources:
  cpus: 1
  memory_mb: 1500
  time_limit_min: 30
slurm:
  max_running: 50
