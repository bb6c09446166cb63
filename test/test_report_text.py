"""The text report of ``trc replay`` reads its values through the same output rule as the
JSON and CSV rows, from only the columns it shows; the process's malloc setting."""
import dataclasses
import math

from bag_data import sine_recording

from trc_monitor.app.replay import replay_bag
from trc_monitor.app.report import TEXT_SEGMENT_FIELDS, segment_row, text_report
from trc_monitor.app.rows import segment_values
from trc_monitor.storage.writer import write_recording

CUSTOM = {'trc_monitor.line': 'tehran_line1', 'trc_monitor.vehicle': 'tehran_metro',
          'trc_monitor.start_chainage_m': '0.0'}


def test_text_report_values_are_those_of_the_report_rows(tmp_path):
    write_recording(tmp_path / 'b', sine_recording(20.0, custom=CUSTOM))
    res = replay_bag(tmp_path / 'b').result
    assert len(res.segments) >= 3
    first = res.segments[0]
    broken = dataclasses.replace(first, traverse=dataclasses.replace(first.traverse,
                                                                     wz=math.nan))
    for s in [*res.segments, broken]:
        full = segment_row(s)
        assert segment_values(s, TEXT_SEGMENT_FIELDS) == {k: full[k] for k in
                                                          TEXT_SEGMENT_FIELDS}
    assert segment_row(broken)['valid'] is False            # the rule applied to W_z
    res.segments.append(broken)
    line = text_report(res)[2 + len(res.segments) - 1]
    assert line.split()[0] == first.traverse.segment_id and line.split()[-1] == 'non_finite'


def test_a_replay_process_keeps_freed_heap_memory_on_glibc():
    import platform

    from trc_monitor.cli.replay import keep_heap_memory
    libc, _ = platform.libc_ver()
    assert keep_heap_memory() is (libc == 'glibc')
