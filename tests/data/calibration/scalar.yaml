this is plain text, not a calibration
