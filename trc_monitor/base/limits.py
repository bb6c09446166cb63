"""The documented bounds of the command-line inputs, files and grids (docs/reliability.md).

Each bound is checked before any work, with one error naming the value. The monitor's ROS
parameters have their ranges in :mod:`trc_monitor.monitor.config`; YAML bounds are in
:mod:`trc_monitor.base.resources`.
"""
from __future__ import annotations

#: ``trc wz --fs``: the Sperling band needs >= 60 Hz; 10 kHz is above any carbody IMU rate
WZ_FS_HZ = (60.0, 10_000.0)
#: ``trc wz --window-s``: one period of 0.5 Hz (the band's low edge) up to 10 min
WZ_WINDOW_S = (2.0, 600.0)
#: ``trc wz``: grid samples (duration x fs); 1e8 doubles are 0.8 GB (43 h at 640 Hz)
WZ_MAX_GRID_SAMPLES = 100_000_000
#: a CSV line longer than this is refused (a file without newlines is never read whole)
CSV_MAX_LINE_CHARS = 4096
#: rows of one CSV record (9 h at 640 Hz); the lists of a row cost about 100 bytes
CSV_MAX_ROWS = 20_000_000
#: CSV times: |t| below this many seconds (2^63 ns is 9.2e9 s)
CSV_MAX_ABS_TIME_S = 4.0e9
#: CSV accelerations: |a| at most 200 g (the monitor's largest ``accel_limit_mps2``); 1e200
#: m/s^2 overflowed the squared spectrum into NaN windows marked valid
CSV_MAX_ABS_ACCEL_MPS2 = 200 * 9.80665
#: ``trc simulate``: one simulated run may last at most this long (segment length / speed)
SIM_MAX_RUN_S = 3600.0
#: ``trc simulate --seeds``: profiles per segment and speed
SIM_MAX_SEEDS = 1000
#: ``trc study``: cases of one grid; cases are expanded lazily, the count is checked first
STUDY_MAX_CASES = 100_000
#: ``--workers`` of ``trc fleet``, ``trc study`` and ``trc calibrate``: local worker processes
#: (about 100 MB each; a machine with more cores than this uses ``--scheduler``)
MAX_LOCAL_WORKERS = 256
#: ``trc fleet-synth --degrade``: a segment's vertical acceleration grows at most this much
#: per day (|rate|; 1.0 doubles it every day)
SYNTH_MAX_DEGRADE_PER_DAY = 1.0
#: ``trc fleet-synth --seed``: numpy's seeds are non-negative integers
SYNTH_MAX_SEED = 2**63 - 1
#: train speeds the commands take (``trc predict --speed-kmh``, ``trc simulate --speeds-kmh``)
#: [km/h]: above 0 and below this (the fastest trains run at about 600 km/h)
MAX_SPEED_KMH = 1000.0
