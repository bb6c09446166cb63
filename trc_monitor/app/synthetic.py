"""Synthetic field recordings: a simulated run as a carbody IMU and an odometry stream.

The carbody floor acceleration of the interaction model (:func:`simulate_run`, z down) becomes
what a mounted MEMS accelerometer would report:

- **Mounting.** The sensor's ``+x`` axis points up, ``-y`` to the left (``+y`` to the right) and
  ``+z`` forwards, so ``vertical_axis: '+x'`` and ``lateral_axis: '-y'`` map it to track axes.
- **Gravity.** An accelerometer measures specific force: at rest its up axis reads +g.
- **Noise and bias.** White noise of ``noise_density`` (default 100 micro-g per root hertz, a
  mid-range MEMS part) over the Nyquist band, and a constant bias per axis of up to
  ``bias_mps2``; both seeded. The model has no lateral dynamics, so the lateral and longitudinal
  axes carry noise and bias only.
- **Resolution.** Readings are quantised to ``resolution_mps2`` (default 2^-12 m/s^2, about
  25 micro-g, the order of a 16-bit part's step), far below the noise. A power-of-two step also
  leaves the low bytes of each double zero, which keeps the compressed bags small.
- **Rates.** IMU at 640 Hz (the field test of paper §3), odometry at 50 Hz with the carbody's
  distance as ``pose.position.x`` from the line start and its speed as ``twist.linear.x``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from trc_monitor.base.validate import non_negative, positive
from trc_monitor.monitor.axes import STANDARD_GRAVITY_MPS2
from trc_monitor.simulation.model import LineRun
from trc_monitor.storage.writer import Recording

MICRO_G = 1e-6 * STANDARD_GRAVITY_MPS2


@dataclass(frozen=True, kw_only=True)
class SensorModel:
    """The accelerometer and odometry of a synthetic recording.

    Rates [Hz], white-noise density [m/s^2/sqrt(Hz)], bias and resolution [m/s^2], gravity and
    the first stamp [ns].
    """

    imu_rate_hz: float = 640.0
    odom_rate_hz: float = 50.0
    noise_density_mps2_per_rthz: float = 100 * MICRO_G
    bias_mps2: float = 0.05
    resolution_mps2: float = 2.0 ** -12
    gravity_mps2: float = STANDARD_GRAVITY_MPS2
    start_ns: int = 1_777_622_400_000_000_000        # 2026-05-01T08:00:00Z

    def __post_init__(self) -> None:
        positive('imu_rate_hz', self.imu_rate_hz)
        positive('odom_rate_hz', self.odom_rate_hz)
        non_negative('noise_density_mps2_per_rthz', self.noise_density_mps2_per_rthz)
        non_negative('bias_mps2', self.bias_mps2)
        positive('resolution_mps2', self.resolution_mps2)


def recording_from_run(run: LineRun, *, line_start_m: float, seed: int,
                       sensor: SensorModel = SensorModel(),
                       custom: dict[str, str] | None = None) -> Recording:
    """The IMU and odometry of ``run`` as recorded; ``pose.position.x`` 0 is ``line_start_m``."""
    res = run.result
    rng = np.random.default_rng(seed)
    t_s = res.t_s - res.t_s[0]
    up = -np.asarray(res.carbody_acc_mps2)                # the model's z is down
    n_imu = int(math.floor(t_s[-1] * sensor.imu_rate_hz)) + 1
    ti = np.arange(n_imu) / sensor.imu_rate_hz
    up_i = np.interp(ti, t_s, up)
    sigma = sensor.noise_density_mps2_per_rthz * math.sqrt(sensor.imu_rate_hz / 2)
    bias = rng.uniform(-sensor.bias_mps2, sensor.bias_mps2, 3)
    noise = rng.normal(0.0, sigma, (n_imu, 3)) if sigma > 0 else np.zeros((n_imu, 3))
    acc = noise + bias
    acc[:, 0] += sensor.gravity_mps2 + up_i              # +x up
    acc = np.round(acc / sensor.resolution_mps2) * sensor.resolution_mps2
    period_i = 1e9 / sensor.imu_rate_hz
    imu_ns = sensor.start_ns + np.round(np.arange(n_imu) * period_i).astype(np.int64)
    n_odom = int(math.floor(t_s[-1] * sensor.odom_rate_hz)) + 1
    to = np.arange(n_odom) / sensor.odom_rate_hz
    chain = run.start_chainage_m + np.interp(to, t_s, res.chainage_m)
    speed = np.full(n_odom, run.speed_kmh / 3.6)
    odom_ns = sensor.start_ns + np.round(to * 1e9).astype(np.int64)
    return Recording(imu_stamp_ns=imu_ns, accel_mps2=acc, odom_stamp_ns=odom_ns,
                     pose_x_m=chain - line_start_m, speed_mps=speed, custom=dict(custom or {}))
