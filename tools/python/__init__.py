"""zenea: Velodyne HDL-64E simulation and map building, from Python (docs/python.md).

    import zenea
    revolutions = zenea.read_revolutions("run/capture.pcap", calibration="run/calibration.yaml")
    x = revolutions[0]["x"]              # numpy arrays per revolution: x y z intensity ring time
    result = zenea.map(revolutions)      # or zenea.map("run/capture.pcap", output="run/map")
    result["trajectory"]                 # (N, 8): stamp_s x y z qx qy qz qw, TUM rows

The functions are the library calls the `zenea` command line makes (simulate, map, eval), not a
second implementation.
"""

from ._zenea import (ConfigError, InputError, __version__, evaluate, map, read_revolutions,
                     simulate)

__all__ = ["ConfigError", "InputError", "__version__", "evaluate", "map", "read_revolutions",
           "simulate"]
