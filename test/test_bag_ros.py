"""trc play -> comfort_monitor -> trc record on real DDS equals trc replay of the same bag.

Three processes on loopback: the player publishes a 13 s bag at its recorded pace (with
``/clock``), the live node computes, the recorder writes the node's outputs into an MCAP bag.
The recorded SegmentComfort and ComfortIndex values must equal the offline replay's to 1e-9.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bag_data import sine_recording

pytest.importorskip('rclpy')
pytest.importorskip('trc_monitor_msgs')

from trc_monitor.storage.playback import recording_typestore  # noqa: E402
from trc_monitor.storage.writer import write_recording  # noqa: E402

BIN = Path(sys.executable).parent
PARAMS = """comfort_monitor:
  ros__parameters:
    line: tehran_line1
    vehicle: tehran_metro
    start_chainage_m: 0.0
    vertical_axis: '+z'
    lateral_axis: 'none'
"""


def test_live_playback_equals_replay(tmp_path):
    from rosbags.highlevel import AnyReader
    # a domain of its own: the node it stops must not linger in other tests' publisher counts
    env = dict(os.environ, ROS_DOMAIN_ID=str((int(os.environ['ROS_DOMAIN_ID']) + 117) % 232))
    bag = write_recording(tmp_path / 'in', sine_recording(13.0))
    params = tmp_path / 'params.yaml'
    params.write_text(PARAMS)
    out = tmp_path / 'rec'
    mon = subprocess.Popen([str(BIN / 'comfort_monitor'), '--ros-args', '--params-file',
                            str(params)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           env=env)
    rec = subprocess.Popen([str(BIN / 'trc'), 'record', str(out), '--topics',
                            '/trc/segment_comfort', '/trc/comfort_index', '/trc/alerts'],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    try:
        time.sleep(1.0)
        play = subprocess.run([str(BIN / 'trc'), 'play', str(bag), '--wait-for-subscribers',
                               '--delay-s', '0.5'],
                              capture_output=True, text=True, timeout=60, env=env)
        assert play.returncode == 0, play.stderr
        assert f'played {13 * 640 + 13 * 50} messages' in play.stderr
        time.sleep(0.5)
        mon.send_signal(signal.SIGINT)      # the node flushes what it holds on shutdown
        mon.wait(timeout=20)
        time.sleep(1.0)
        rec.send_signal(signal.SIGINT)
        rec_out = rec.communicate(timeout=20)[0].decode()
    finally:
        for p in (mon, rec):
            if p.poll() is None:
                p.kill()
                p.wait()
    assert rec.returncode == 0, rec_out
    replay = subprocess.run([str(BIN / 'trc'), 'replay', str(bag), '--params', str(params),
                             '--json'], capture_output=True, text=True, timeout=60)
    assert replay.returncode == 0, replay.stderr
    offline = json.loads(replay.stdout)
    ts = recording_typestore()
    live_seg, live_idx = [], []
    with AnyReader([out], default_typestore=ts) as r:
        for conn, _, raw in r.messages():
            m = r.deserialize(raw, conn.msgtype)
            if conn.topic == '/trc/segment_comfort':
                live_seg.append(m)
            elif conn.topic == '/trc/comfort_index':
                live_idx.append(m)
    # the definitions are embedded: an independent MCAP reader decodes the custom messages
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with next(out.glob('*.mcap')).open('rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        decoded = [m for _, _, _, m in reader.iter_decoded_messages(
            topics=['/trc/segment_comfort'])]
    assert [m.segment_id for m in decoded] == [m.segment_id for m in live_seg]
    np.testing.assert_array_equal([m.wz_measured for m in decoded],
                                  [m.wz_measured for m in live_seg])    # NaN: no value
    segs = offline['segments']
    assert [m.segment_id for m in live_seg] == [s['segment_id'] for s in segs]
    assert [s['segment_id'] for s in segs] == ['S01', 'S02', 'S03', 'S04']
    for m, s in zip(live_seg, segs):
        assert m.complete == s['complete'] and m.valid == s['valid']
        if s['wz_measured'] is not None:
            assert m.sample_count == s['n_samples']
            assert abs(m.wz_measured - s['wz_measured']) <= 1e-9
            assert abs(m.wz_predicted - s['wz_predicted']) <= 1e-9
    wins = offline['windows']
    assert len(live_idx) == len(wins) >= 5
    for m, w in zip(live_idx, wins):
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == w['t_end_ns']
        assert m.valid_vertical == w['valid'] and m.segment_id == w['segment_id']
        if w['valid']:
            assert abs(m.wz_vertical - w['wz_vertical']) <= 1e-9
            assert abs(m.chainage_m - w['chainage_m']) <= 1e-9
