route:
  speed_mps: fast
