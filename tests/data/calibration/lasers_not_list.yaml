num_lasers: 16
distance_resolution: 0.002
lasers: 16
