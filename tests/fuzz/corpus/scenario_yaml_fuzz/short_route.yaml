route:
  waypoints: [[0, 0]]
