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


def test_standard_all_gives_the_time_filtered_indices_of_a_sine(tmp_path, capsys):
    # 20 s of a 4 Hz sine, amplitude 0.2: each index from its definition (steady state)
    from trc_monitor.comfort.weighting import iso_weighting
    amp = 0.2
    assert main(['wz', str(sine_file(tmp_path, seconds=20.0, amp=amp)), '--standard', 'all',
                 '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['standard'] == 'all' and len(report['standards']) == 1
    piece = report['standards'][0]
    assert piece['t_start_s'] == 0 and piece['samples'] == int(20 * FS)
    en = piece['en12299']
    assert en['index'] == 'C_cz' and [b['t_start_s'] for b in en['blocks']] == [0, 5, 10, 15]
    # C_c = |Wb(4 Hz)| A / sqrt 2 (the analog definition), after the first block
    want_cc = iso_weighting(4.0, curve='Wb') * amp / np.sqrt(2)
    for b in en['blocks'][1:]:
        assert b['cc_mps2'] == pytest.approx(want_cc, rel=0.01)
    assert en['nmv'] is None and 'x, y and z' in en['nmv_reason']
    # ISO 2631-1 Table 3: Wk at 4 Hz is 0.967; a sine has crest sqrt 2 and VDV A_w (3T/8)^(1/4)
    iso = piece['iso2631']
    a_w = 0.967 * amp
    assert iso['curve'] == 'Wk'
    assert iso['aw_mps2'] == pytest.approx(a_w / np.sqrt(2), rel=0.01)
    # (the sine's onset at t = 0 overshoots the steady peak by a few % through the filters)
    assert iso['crest_factor'] == pytest.approx(np.sqrt(2), rel=0.05)
    assert iso['vdv_mps175'] == pytest.approx(a_w * (3 * 20.0 / 8) ** 0.25, rel=0.015)
    assert iso['basic_method_sufficient'] is True and iso['reasons'] == []
    # eq. 7 on the B(f)-filtered sine; four equal blocks sum to 4^(1/10) times one
    sp = piece['sperling_time']
    want_wz = 4.42 * (amp / np.sqrt(2) * b_vertical(4.0)) ** 0.3
    for b in sp['blocks'][1:]:
        assert b['wz'] == pytest.approx(want_wz, rel=0.005)
    assert sp['interval_total'] == pytest.approx(4 ** 0.1 * want_wz, rel=0.005)


def test_standard_one_at_a_time_and_the_table(tmp_path, capsys):
    path = sine_file(tmp_path, seconds=12.0)
    assert main(['wz', str(path), '--json']) == 0
    assert 'standards' not in json.loads(capsys.readouterr().out)
    assert main(['wz', str(path), '--axis', 'lateral', '--standard', 'en12299', '--json']) == 0
    piece = json.loads(capsys.readouterr().out)['standards'][0]
    assert piece['en12299']['index'] == 'C_cy' and piece['en12299']['curve'] == 'Wd'
    assert 'iso2631' not in piece and 'sperling_time' not in piece
    assert len(piece['en12299']['blocks']) == 2          # 12 s: two whole 5 s blocks
    assert main(['wz', str(path), '--standard', 'iso2631']) == 0
    out = capsys.readouterr().out
    assert 'ISO 2631-1 (Wk): a_w' in out and 'EN 12299' not in out
