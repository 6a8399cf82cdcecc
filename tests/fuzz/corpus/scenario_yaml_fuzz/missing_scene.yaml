scene:
  file: no_such_scene.glb
route:
  waypoints: [[0, 0], [10, 0]]
