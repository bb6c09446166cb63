"""A sine feed for the DDS node tests: Imu and Odometry publishers in a namespace, stamps going on.

The vertical sensor axis (``axis``, 0 = x, 2 = z) carries g + A sin(2 pi f t). Windows start on
whole seconds, so every window of a whole-Hz sine holds the same samples: its W_z is the FFT
reference of test/reference.py over one window, and close to the closed form
W_z = 4.42 (A B(f) / sqrt 2)^0.3 (paper eq. 7), less what the linear detrend takes.
"""
import time

import numpy as np
from nav_msgs.msg import Odometry
from reference import b_vertical, wz_reference
from ros_data import FS, ODOM_HZ, T0_NS, G
from sensor_msgs.msg import Imu

from trc_monitor.ros.convert import to_time


def closed_form_wz(amp, f_hz):
    return 4.42 * (amp / np.sqrt(2) * b_vertical(f_hz)) ** 0.3


def expected_wz(amp, f_hz, window_s):
    """The reference W_z of one window of the sine (phase 0 at the window start)."""
    t = np.arange(int(round(window_s * FS))) / FS
    return wz_reference(amp * np.sin(2 * np.pi * f_hz * t), FS)


class SineFeed:
    def __init__(self, node, *, ns='', amp, f_hz=4.0, axis=2, speed_mps=10.0):
        prefix = ns.rstrip('/') + '/' if ns else ''
        self.imu_pub = node.create_publisher(Imu, f'{prefix}imu/data', 1000)
        self.odom_pub = node.create_publisher(Odometry, f'{prefix}odom', 100)
        self.amp, self.f_hz, self.axis, self.speed = amp, f_hz, axis, speed_mps
        self.n = 0                  # IMU samples sent so far (the stamps go on)

    def send(self, seconds, *, speedup=2.0, chunk=32):
        """``seconds`` of samples, published ``speedup`` times faster than their stamps."""
        start = time.monotonic()
        first = self.n
        total = int(round(seconds * FS))
        per_odom = int(FS / ODOM_HZ)
        imu, odom = Imu(), Odometry()
        imu.header.frame_id = 'carbody_imu'
        for k in range(0, total, chunk):
            due = start + k / FS / speedup
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            for i in range(first + k, first + min(k + chunk, total)):
                t_s = i / FS
                stamp = to_time(T0_NS + int(round(t_s * 1e9)))
                if i % per_odom == 0:
                    odom.header.stamp = stamp
                    odom.twist.twist.linear.x = self.speed
                    odom.pose.pose.position.x = self.speed * t_s
                    self.odom_pub.publish(odom)
                acc = [0.0, 0.0, 0.0]
                acc[self.axis] = G + self.amp * np.sin(2 * np.pi * self.f_hz * t_s)
                imu.header.stamp = stamp
                a = imu.linear_acceleration
                a.x, a.y, a.z = acc
                self.imu_pub.publish(imu)
        self.n = first + total
