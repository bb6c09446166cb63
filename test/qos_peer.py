"""The other process of test_record_qos (QoS is matched between DDS participants of processes).

    python test/qos_peer.py source N   # latched alert first, then N best-effort Imu messages
    python test/qos_peer.py late       # a late TRANSIENT_LOCAL alert subscriber: prints it
    python test/qos_peer.py imu reliable|best_effort N   # N Imu messages with that reliability

A publishing mode waits for a line on stdin before publishing, and for another before it exits.
"""
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu
from trc_monitor_msgs.msg import ComfortAlert

LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def source(n):
    node = rclpy.create_node('trc_test_qos_source')
    imu_pub = node.create_publisher(Imu, '/imu/data', qos_profile_sensor_data)
    alert_pub = node.create_publisher(ComfortAlert, '/trc/alerts', LATCHED)
    alert = ComfortAlert()
    alert.segment_id, alert.text = 'S09', 'W_z above 2.5'
    alert_pub.publish(alert)                  # before the recorder is there
    print('alert sent', flush=True)
    sys.stdin.readline()                      # the test says when the recorder listens
    msg = Imu()
    for i in range(n):
        msg.header.stamp.nanosec = i
        imu_pub.publish(msg)
        time.sleep(0.002)
    print('imu sent', flush=True)
    sys.stdin.readline()
    return 0


def imu(reliability, n):
    node = rclpy.create_node(f'trc_test_qos_imu_{reliability}')
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy[reliability.upper()])
    pub = node.create_publisher(Imu, '/imu/data', qos)
    print('ready', flush=True)
    sys.stdin.readline()
    msg = Imu()
    for i in range(n):
        msg.header.stamp.nanosec = i
        pub.publish(msg)
        time.sleep(0.002)
    print('imu sent', flush=True)
    sys.stdin.readline()
    return 0


def late():
    node = rclpy.create_node('trc_test_qos_late')
    got = []
    node.create_subscription(ComfortAlert, '/trc/alerts', got.append, LATCHED)
    end = time.monotonic() + 10
    while not got and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    for m in got:
        print(f'alert {m.segment_id} {m.text}', flush=True)
    return 0 if got else 1


if __name__ == '__main__':
    rclpy.init()
    if sys.argv[1] == 'source':
        sys.exit(source(int(sys.argv[2])))
    if sys.argv[1] == 'imu':
        sys.exit(imu(sys.argv[2], int(sys.argv[3])))
    sys.exit(late())
