# The plaza drive's accuracy against the range noise, over 25 seeds (each seed its own plaza:
# the generator's layout and the sensor's noise draws), 5 s of driving per job: 100 jobs.
#   zenea sweep scenarios/sweeps/plaza_noise_seeds.yaml -o run/sweep    (docs/sweeps.md)
scenario: ../plaza_loop.yaml
set:
  run.duration_s: 5
  outputs.ground_truth_format: compact   # 3 MB of truth per second of drive instead of 39
axes:
  noise.sigma_m: [0.005, 0.01, 0.0167, 0.03]
  seed: [1..25]
methods: [paper, refined]
resources:
  cpus: 1
  memory_mb: 1000
  time_limit_min: 20
slurm:
  max_running: 50
