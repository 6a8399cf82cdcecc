num_lasers: 16
distance_resolution: 0.002
lasers: [&a {laser_id: 0, rot_correction: 0}, *a]
