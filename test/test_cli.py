"""The trc wz command: output, and one error line for every kind of bad input."""
import json
import subprocess
import sys

import numpy as np
import pytest
from reference import b_vertical

from trc_monitor.cli import main

FS = 640.0


def write_csv(path, t, a, header='time_s,accel_mps2'):
    lines = [header] + [f'{float(ti)!r},{float(ai)!r}' for ti, ai in zip(t, a)]
    path.write_text('\n'.join(lines) + '\n')
    return path


def sine_file(tmp_path, seconds=10.0, amp=0.2, f=4.0, fs=FS):
    t = np.arange(int(seconds * fs)) / fs
    return write_csv(tmp_path / 'rec.csv', t, 9.81 + amp * np.sin(2 * np.pi * f * t))


def test_json_report_of_a_sine(tmp_path, capsys):
    assert main(['wz', str(sine_file(tmp_path)), '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    # 10 s of a 4 Hz sine: whole periods, so W_z = 4.42 (A B(f) / sqrt 2)^0.3 (linear detrend
    # removes the sine's small projection on the ramp, hence 1e-3)
    expect = 4.42 * (0.2 / np.sqrt(2) * b_vertical(4.0)) ** 0.3
    assert report['wz'] == pytest.approx(expect, rel=1e-3)
    assert report['fs_hz'] == FS
    assert len(report['windows']) == 6
    assert set(report['windows'][0]) >= {'t_start_s', 't_end_s', 'wz', 'valid'}
    assert [w['t_start_s'] for w in report['windows']] == [0, 1, 2, 3, 4, 5]


def test_table_output_and_options(tmp_path, capsys):
    path = sine_file(tmp_path, seconds=6.0)
    assert main(['wz', str(path), '--axis', 'lateral', '--window-s', '2', '--hop-s', '2']) == 0
    out = capsys.readouterr().out
    assert 'W_z (whole record' in out and out.count(' yes') == 3


@pytest.mark.parametrize('case,match', [
    ('missing', 'cannot open'),
    ('columns', "no column 'accel'"),
    ('nan', 'line 5'),
    ('inf', 'is not finite'),
    ('backwards', 'does not increase'),
    ('short', 'need >= 3200 samples'),
    ('slow', 'fs=50 Hz must be >= 60 Hz'),
    ('text', 'cannot read'),
    ('empty', 'the file is empty'),
])
def test_bad_input_gets_one_error_line(tmp_path, capsys, case, match):
    t = np.arange(7000) / FS
    a = np.sin(t)
    args = []
    if case == 'missing':
        path = tmp_path / 'nope.csv'
    elif case == 'columns':
        path = write_csv(tmp_path / 'c.csv', t, a)
        args = ['--accel-col', 'accel']
    elif case in ('nan', 'inf'):
        a[3] = np.nan if case == 'nan' else np.inf
        path = write_csv(tmp_path / 'n.csv', t, a)
    elif case == 'backwards':
        t[100] = t[98]
        path = write_csv(tmp_path / 'b.csv', t, a)
    elif case == 'short':
        path = write_csv(tmp_path / 's.csv', t[:2000], a[:2000])
    elif case == 'slow':
        path = write_csv(tmp_path / 'f.csv', np.arange(600) / 50.0, np.zeros(600))
    elif case == 'text':
        path = tmp_path / 't.csv'
        path.write_text('time_s,accel\n0.0,abc\n')
    else:
        path = tmp_path / 'e.csv'
        path.write_text('')
    assert main(['wz', str(path), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: ') and err.count('\n') == 1, err
    assert match in err


def test_console_script_prints_no_traceback(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'trc_monitor.cli', 'wz',
                           str(tmp_path / 'x.csv')], capture_output=True, text=True)
    assert proc.returncode == 2
    assert 'Traceback' not in proc.stderr and proc.stderr.startswith('error: ')
