"""Write IMU and odometry streams as a rosbag2 bag (sqlite3 or MCAP) with rosbags' writer.

Messages are serialized by rosbags' typestore (ROS 2 Kilted definitions), so a bag written here
carries the standard message definitions and type hashes and opens in any rosbag2 reader,
Foxglove included. MCAP bags are written with zstd-compressed chunks.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.errors import BagError, InputError
from trc_monitor.base.validate import choice
from trc_monitor.storage.records import IMU_TYPE, ODOM_TYPE

STORAGES = ('mcap', 'sqlite3')


@dataclass(frozen=True, kw_only=True)
class Recording:
    """What a bag of the monitor's inputs holds. Stamps in integer ns; sensor-axis accelerations.

    ``imu_log_ns`` / ``odom_log_ns`` are when each message was recorded (default: its stamp).
    """

    imu_stamp_ns: NDArray[np.int64]
    accel_mps2: NDArray[np.float64]            # (n, 3) specific force in the sensor frame
    odom_stamp_ns: NDArray[np.int64]
    pose_x_m: NDArray[np.float64]
    speed_mps: NDArray[np.float64]
    imu_frame: str = 'imu_link'
    odom_frame: str = 'odom'
    base_frame: str = 'base_link'
    imu_topic: str = '/imu/data'
    odom_topic: str = '/odom'
    imu_log_ns: NDArray[np.int64] | None = None
    odom_log_ns: NDArray[np.int64] | None = None
    custom: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n, m = np.shape(self.imu_stamp_ns)[0], np.shape(self.odom_stamp_ns)[0]
        if np.shape(self.accel_mps2) != (n, 3):
            raise InputError(f'accel_mps2 shape {np.shape(self.accel_mps2)} must be ({n}, 3)')
        for name, a in (('pose_x_m', self.pose_x_m), ('speed_mps', self.speed_mps)):
            if np.shape(a) != (m,):
                raise InputError(f'{name} shape {np.shape(a)} must be ({m},)')


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_KILTED)


def write_recording(path: str | Path, rec: Recording, *, storage: str = 'mcap',
                    overwrite: bool = False) -> Path:
    """Write ``rec`` as a rosbag2 bag folder at ``path``; messages in log-time order."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    choice('storage', storage, STORAGES)
    out = Path(path)
    if out.exists():
        if not overwrite:
            raise BagError(f'{out}: exists; choose a new folder')
        shutil.rmtree(out)
    ts = _typestore()
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    ilog = rec.imu_stamp_ns if rec.imu_log_ns is None else rec.imu_log_ns
    olog = rec.odom_stamp_ns if rec.odom_log_ns is None else rec.odom_log_ns
    order = np.argsort(np.r_[ilog, olog], kind='stable')
    writer = Writer(out, version=9, storage_plugin=plugin)
    if storage == 'mcap':
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    for k, v in sorted(rec.custom.items()):
        writer.set_custom_data(k, v)
    try:
        _write(writer, rec, ts, order, ilog, olog)
    except OSError as err:
        raise BagError(f'{out}: cannot write the bag: {err}') from err
    return out


def _write(writer: Any, rec: Recording, ts: Any, order: NDArray[np.int64],
           ilog: NDArray[np.int64], olog: NDArray[np.int64]) -> None:
    t = ts.types
    imu_t, odom_t = t[IMU_TYPE], t[ODOM_TYPE]
    z9, z36 = np.zeros(9), np.zeros(36)
    acc_cov = np.diag([1e-4] * 3).ravel()
    vec, quat = t['geometry_msgs/msg/Vector3'], t['geometry_msgs/msg/Quaternion']
    ident = quat(x=0.0, y=0.0, z=0.0, w=1.0)
    zero = vec(x=0.0, y=0.0, z=0.0)
    n_imu = len(ilog)

    def header(t_ns: int, frame: str) -> Any:
        return t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](
            sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000)), frame_id=frame)

    with writer:
        ci = writer.add_connection(rec.imu_topic, IMU_TYPE, typestore=ts)
        co = writer.add_connection(rec.odom_topic, ODOM_TYPE, typestore=ts)
        pose_t, twist_t = t['geometry_msgs/msg/PoseWithCovariance'], t[
            'geometry_msgs/msg/TwistWithCovariance']
        point, pose, twist = (t['geometry_msgs/msg/Point'], t['geometry_msgs/msg/Pose'],
                              t['geometry_msgs/msg/Twist'])
        for j in order.tolist():
            if j < n_imu:
                a = rec.accel_mps2[j]
                msg = imu_t(header=header(int(rec.imu_stamp_ns[j]), rec.imu_frame),
                            orientation=ident, orientation_covariance=np.r_[-1.0, z9[1:]],
                            angular_velocity=zero, angular_velocity_covariance=np.r_[-1.0,
                                                                                     z9[1:]],
                            linear_acceleration=vec(x=float(a[0]), y=float(a[1]),
                                                    z=float(a[2])),
                            linear_acceleration_covariance=acc_cov)
                writer.write(ci, int(ilog[j]), ts.serialize_cdr(msg, IMU_TYPE))
            else:
                i = j - n_imu
                msg = odom_t(
                    header=header(int(rec.odom_stamp_ns[i]), rec.odom_frame),
                    child_frame_id=rec.base_frame,
                    pose=pose_t(pose=pose(position=point(x=float(rec.pose_x_m[i]), y=0.0,
                                                         z=0.0), orientation=ident),
                                covariance=z36),
                    twist=twist_t(twist=twist(
                        linear=vec(x=float(rec.speed_mps[i]), y=0.0, z=0.0), angular=zero),
                        covariance=z36))
                writer.write(co, int(olog[i]), ts.serialize_cdr(msg, ODOM_TYPE))
