"""trc record adapts to the offered QoS and stores it; trc play offers it again (real DDS).

A BEST_EFFORT Imu publisher (``qos_profile_sensor_data``, as IMU drivers use) gets no message
through to a RELIABLE subscription of another process, and an alert published TRANSIENT_LOCAL
before the recorder started reaches only a TRANSIENT_LOCAL one: both are recorded only if the
recorder adapts. The publishers and the late subscriber are another process (test/qos_peer.py).
"""
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

rclpy = pytest.importorskip('rclpy')
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy  # noqa: E402

from trc_monitor.ros.bag_player import BagPlayer  # noqa: E402
from trc_monitor.ros.bag_recorder import BagRecorder  # noqa: E402

PEER = Path(__file__).resolve().parent / 'qos_peer.py'
N_IMU = 50


class Spinner:
    def __init__(self, ctx, *nodes):
        self.ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        for n in nodes:
            self.ex.add_node(n)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=lambda: [self.ex.spin_once(timeout_sec=0.02)
                                                       for _ in iter(self.stop.is_set, True)],
                                       daemon=True)
        self.thread.start()

    def close(self):
        self.stop.set()
        self.thread.join(timeout=5)
        self.ex.shutdown()


def wait_for(cond, timeout=10.0):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        time.sleep(0.02)
    return cond()


@pytest.fixture
def ctx():
    c = rclpy.Context()
    rclpy.init(context=c)
    yield c
    rclpy.shutdown(context=c)


def test_record_adapts_stores_and_play_offers_the_qos_again(tmp_path, ctx):
    src = subprocess.Popen([sys.executable, str(PEER), 'source', str(N_IMU)], text=True,
                           stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    out = tmp_path / 'rec'
    try:
        assert src.stdout.readline().strip() == 'alert sent'
        rec = BagRecorder(out, topics=('/imu/data', '/trc/alerts'), context=ctx)
        spin = Spinner(ctx, rec)
        try:
            assert wait_for(lambda: len(rec.subs) == 2 and all(
                rec.count_publishers(t) == 1 for t in rec.subs)), rec.conns
            assert wait_for(lambda: rec.counts['/trc/alerts'] == 1, timeout=5), rec.counts
            time.sleep(0.5)                  # let the Imu subscription match on both sides
            src.stdin.write('go\n')
            src.stdin.flush()
            assert src.stdout.readline().strip() == 'imu sent'
            assert wait_for(lambda: rec.counts['/imu/data'] == N_IMU, timeout=5), rec.counts
        finally:
            spin.close()
            rec.close()
            rec.destroy_node()
    finally:
        src.communicate('done\n', timeout=10)
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert topics['/imu/data']['message_count'] == N_IMU
    assert topics['/trc/alerts']['message_count'] == 1
    (imu_q,) = topics['/imu/data']['topic_metadata']['offered_qos_profiles']
    (alert_q,) = topics['/trc/alerts']['topic_metadata']['offered_qos_profiles']
    assert (imu_q['reliability'], imu_q['durability']) == ('best_effort', 'volatile')
    assert (alert_q['reliability'], alert_q['durability']) == ('reliable', 'transient_local')

    # play it back: the same QoS offered again; a late TRANSIENT_LOCAL subscriber gets the alert
    player = BagPlayer(out, topics=(), rate=10.0, loop=False, clock_hz=10.0, context=ctx)
    spin = Spinner(ctx, player)
    try:
        qos = {p.topic_name: p.qos_profile for p in player.pubs.values()}
        assert qos['/imu/data'].reliability == ReliabilityPolicy.BEST_EFFORT
        assert qos['/trc/alerts'].durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert player.play_once(threading.Event()) and player.published == N_IMU + 1
        late = subprocess.run([sys.executable, str(PEER), 'late'], capture_output=True,
                              text=True, timeout=30)
        assert late.returncode == 0, late.stdout + late.stderr
        assert late.stdout.splitlines() == ['alert S09 W_z above 2.5']
    finally:
        spin.close()
        player.close()
        player.destroy_node()


def test_a_later_best_effort_publisher_makes_the_recorder_subscribe_again(tmp_path, ctx):
    peers = {r: subprocess.Popen([sys.executable, str(PEER), 'imu', r, str(N_IMU)], text=True,
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE)
             for r in ('reliable',)}
    out = tmp_path / 'rec'
    try:
        assert peers['reliable'].stdout.readline().strip() == 'ready'
        rec = BagRecorder(out, topics=('/imu/data',), context=ctx)
        spin = Spinner(ctx, rec)
        try:
            assert wait_for(lambda: '/imu/data' in rec.qos)
            assert rec.qos['/imu/data'].reliability == ReliabilityPolicy.RELIABLE
            peers['best_effort'] = subprocess.Popen(
                [sys.executable, str(PEER), 'imu', 'best_effort', str(N_IMU)], text=True,
                stdin=subprocess.PIPE, stdout=subprocess.PIPE)
            assert peers['best_effort'].stdout.readline().strip() == 'ready'
            assert wait_for(lambda: rec.qos['/imu/data'].reliability
                            == ReliabilityPolicy.BEST_EFFORT), rec.qos
            time.sleep(0.5)                  # let the new subscription match both publishers
            for p in peers.values():
                p.stdin.write('go\n')
                p.stdin.flush()
                assert p.stdout.readline().strip() == 'imu sent'
            assert wait_for(lambda: rec.counts['/imu/data'] == 2 * N_IMU, timeout=5), rec.counts
        finally:
            spin.close()
            rec.close()
            rec.destroy_node()
    finally:
        for p in peers.values():
            p.communicate('done\n', timeout=10)
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    (topic,) = meta['topics_with_message_count']
    assert topic['message_count'] == 2 * N_IMU
    assert sorted(q['reliability'] for q in topic['topic_metadata']['offered_qos_profiles']) == [
        'best_effort', 'reliable']
