num_lasers: [64
lasers: {{]]
