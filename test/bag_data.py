"""Small recordings for the bag tests, written with the real writers into tmp_path.

``sine_recording``: the train at a constant speed with a vertical sine on top of gravity, the
sensor mounted z up. Its W_z is known in closed form from the comfort core's tested pieces, but
the bag tests only need exact round trips and the same numbers on every path.
"""
import numpy as np

from trc_monitor.storage.writer import Recording

T0 = 1_777_622_400_000_000_000
G = 9.80665


def sine_recording(seconds=12.0, *, fs=640.0, odom_hz=50.0, speed_mps=10.0, amp=0.3, f_hz=2.0,
                   seed=3, custom=None, start_x=0.0, noise=0.02, phase=0.0):
    n = int(seconds * fs)
    t = np.arange(n) / fs
    rng = np.random.default_rng(seed)
    acc = np.zeros((n, 3))
    acc[:, 2] = G + amp * np.sin(2 * np.pi * f_hz * t + phase) + rng.normal(0, noise, n)
    acc[:, 1] = rng.normal(0, noise, n)
    acc[:, 0] = rng.normal(0, noise, n)
    m = int(seconds * odom_hz)
    to = np.arange(m) / odom_hz
    return Recording(imu_stamp_ns=T0 + np.round(t * 1e9).astype(np.int64), accel_mps2=acc,
                     odom_stamp_ns=T0 + np.round(to * 1e9).astype(np.int64),
                     pose_x_m=start_x + speed_mps * to, speed_mps=np.full(m, speed_mps),
                     custom=dict(custom or {}))
