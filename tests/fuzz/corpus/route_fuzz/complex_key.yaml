closed: true
? [1, 2]
: 3
waypoints:
  - {x_m: 0, y_m: 0, speed_mps: 1}
  - {x_m: 10, y_m: 0, speed_mps: 1}
