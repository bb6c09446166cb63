"""Synthetic carbody and odometry streams shared by the node tests and the feeder process."""
import numpy as np

G = 9.80665
FS = 640.0
ODOM_HZ = 50.0
T0_NS = 1_700_000_000_000_000_000


def imu_samples(seconds, *, rough_until_s=None, seed=7):
    """Stamps and (n, 3) sensor accelerations: the sensor's +z is up, +y left, plus gravity.

    Vertical: 1.2 Hz bounce of 0.25 m/s^2 and noise; until ``rough_until_s`` a 6 Hz component
    of 1.5 m/s^2 makes the ride rough (W_z well above 2.5)."""
    n = int(round(seconds * FS))
    t_s = np.arange(n) / FS
    rng = np.random.default_rng(seed)
    z = G + 0.25 * np.sin(2 * np.pi * 1.2 * t_s) + 0.02 * rng.standard_normal(n)
    if rough_until_s is not None:
        z += np.where(t_s < rough_until_s, 1.5 * np.sin(2 * np.pi * 6.0 * t_s), 0.0)
    y = 0.1 * np.sin(2 * np.pi * 0.9 * t_s) + 0.02 * rng.standard_normal(n)
    x = 0.02 * rng.standard_normal(n)
    t_ns = T0_NS + np.round(t_s * 1e9).astype(np.int64)
    return t_ns, np.c_[x, y, z]


def odom_samples(seconds, *, speed_mps=15.0):
    """(t_ns, speed, pose_x) at 50 Hz, constant speed from pose x = 0."""
    n = int(round(seconds * ODOM_HZ)) + 1
    t_s = np.arange(n) / ODOM_HZ
    return T0_NS + np.round(t_s * 1e9).astype(np.int64), np.full(n, speed_mps), speed_mps * t_s


def interleave(imu_t, odom_t):
    """Arrival order of a live system: every message in stamp order (odometry first on ties)."""
    events = [(int(t), 0, i) for i, t in enumerate(odom_t)] + [
        (int(t), 1, i) for i, t in enumerate(imu_t)]
    return sorted(events)
