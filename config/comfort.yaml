# Defaults of the comfort core (trc wz, and later the monitor node). SI units: s, Hz.
# Why these values: docs/comfort-core.md.
window_s: 5.0        # EN 12299 C_c interval; 0.2 Hz resolution resolves the 0.5 Hz band edge
hop_s: 1.0           # one value a second: a 40 m segment at 100 km/h (1.4 s) stays visible
max_gap_s: 0.05      # a window with a hole longer than this (32 samples at 640 Hz) is invalid
restart_gap_s: 10.0  # a hole longer than this starts a new grid instead of interpolating it
reorder_s: 0.05      # how long the stream holds samples to put late ones back in order
