"""A publisher process for the live fault test: good data with faults in between.

    python test/ros_fault_feed.py PHASE_S

Good 640 Hz Imu (+z up, gravity) and 50 Hz odometry at 15 m/s, and after each PHASE_S of it one
fault: a future stamp (+3e8 s), a burst (10x the rate for 0.3 s), a silence (1 s, stamps move on
with it), huge values (5 samples of 1e200 m/s^2) and NaN (5 samples). Prints one JSON line: for
each fault its name, the stamp at which good data resumes and the wall time (CLOCK_MONOTONIC) at
which it was published.
"""
import json
import sys
import time

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from ros_data import FS, T0_NS, G
from sensor_msgs.msg import Imu

from trc_monitor.ros.convert import to_time

PERIOD_NS = int(round(1e9 / FS))


def plan(phase_s):
    """(wall offset s, stamp ns, z or None for odometry, x) in publication order; faults."""
    rows, faults = [], []
    rng = np.random.default_rng(3)
    st = {'s': T0_NS, 'w': 0.0, 'k': 0}

    def sample(z, *, wall_step=1.0 / FS, stamp=None):
        k = st['k']
        if k % 64 in (0, 13, 26, 38, 51):          # 5 of 64 samples: 50 Hz odometry
            rows.append((st['w'], st['s'], None, 15.0 * (st['s'] - T0_NS) * 1e-9))
        rows.append((st['w'], st['s'] if stamp is None else stamp, z, 0.0))
        st['s'] += PERIOD_NS
        st['w'] += wall_step
        st['k'] += 1

    def good(seconds):
        for _ in range(int(seconds * FS)):
            sample(G + 0.3 * np.sin(2 * np.pi * 1.5 * st['w']) + 0.05 * rng.standard_normal())

    def mark(name):
        faults.append({'name': name, 'resume_ns': st['s'], 'wall': st['w']})

    good(phase_s)
    rows.append((st['w'], st['s'] + 300_000_000 * 1_000_000_000, G, 0.0))   # future stamp
    mark('future stamp')
    good(phase_s)
    for _ in range(int(0.3 * FS * 10)):                                      # burst
        sample(G + 0.05 * rng.standard_normal(), wall_step=0.1 / FS)
    mark('burst')
    good(phase_s)
    st['s'] += 1_000_000_000                                                 # silence
    st['w'] += 1.0
    mark('silence')
    good(phase_s)
    for _ in range(5):
        sample(1e200)                                                        # huge values
    mark('huge values')
    good(phase_s)
    for _ in range(5):
        sample(float('nan'))                                                 # NaN
    mark('nan')
    good(phase_s)
    return rows, faults


def main():
    phase_s = float(sys.argv[1])
    rows, faults = plan(phase_s)
    rclpy.init()
    node = rclpy.create_node('trc_test_fault_feed')
    imu_pub = node.create_publisher(Imu, '/imu/data', 1000)
    odom_pub = node.create_publisher(Odometry, '/odom', 100)
    deadline = time.monotonic() + 20
    while imu_pub.get_subscription_count() == 0 or odom_pub.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            print('no subscriber', flush=True)
            return 1
        time.sleep(0.05)
    time.sleep(0.3)
    imu, odom = Imu(), Odometry()
    imu.header.frame_id = 'carbody_imu'
    odom.twist.twist.linear.x = 15.0
    start = time.monotonic()
    for wall, stamp, z, x in rows:
        delay = start + wall - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        if z is None:
            odom.header.stamp = to_time(stamp)
            odom.pose.pose.position.x = x
            odom_pub.publish(odom)
        else:
            imu.header.stamp = to_time(stamp)
            imu.linear_acceleration.z = z
            imu_pub.publish(imu)
    time.sleep(0.2)
    for f in faults:
        f['wall'] += start
    print(json.dumps({'faults': faults, 'end': time.monotonic()}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
