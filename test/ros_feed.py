"""A publisher process for the node tests: the ros_data streams, at their recorded pace.

    python test/ros_feed.py SECONDS ROUGH_UNTIL_S

It waits until comfort_monitor subscribes, publishes every Imu and Odometry message when its
stamp is due (relative to the first), prints the counts and exits.
"""
import sys
import time

import rclpy
from nav_msgs.msg import Odometry
from ros_data import T0_NS, imu_samples, interleave, odom_samples
from sensor_msgs.msg import Imu

from trc_monitor.ros.convert import to_time


def main():
    seconds, rough = float(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('trc_test_feed')
    imu_pub = node.create_publisher(Imu, '/imu/data', 100)
    odom_pub = node.create_publisher(Odometry, '/odom', 100)
    deadline = time.monotonic() + 20
    while (imu_pub.get_subscription_count() == 0 or odom_pub.get_subscription_count() == 0):
        if time.monotonic() > deadline:
            print('no subscriber', flush=True)
            return 1
        time.sleep(0.05)
    time.sleep(0.3)
    t, acc = imu_samples(seconds, rough_until_s=rough)
    ot, ov, ox = odom_samples(seconds)
    start = time.monotonic()
    n_imu = n_odom = 0
    imu, odom = Imu(), Odometry()
    imu.header.frame_id = 'carbody_imu'
    for stamp, kind, i in interleave(t, ot):
        due = start + (stamp - T0_NS) * 1e-9
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        if kind == 1:
            imu.header.stamp = to_time(stamp)
            a = imu.linear_acceleration
            a.x, a.y, a.z = float(acc[i, 0]), float(acc[i, 1]), float(acc[i, 2])
            imu_pub.publish(imu)
            n_imu += 1
        else:
            odom.header.stamp = to_time(stamp)
            odom.twist.twist.linear.x = float(ov[i])
            odom.pose.pose.position.x = float(ox[i])
            odom_pub.publish(odom)
            n_odom += 1
    time.sleep(0.2)
    print(f'sent imu={n_imu} odom={n_odom} in {time.monotonic() - start:.2f} s', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
