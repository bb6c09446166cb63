"""trc catalog and trc predict: stable JSON keys, Table 7 end to end, one error per mistake."""
import json

import pytest

from trc_monitor.cli import main


def run_json(capsys, argv):
    assert main(argv + ['--json']) == 0
    return json.loads(capsys.readouterr().out)


def test_catalog_lists_every_kind_by_name(capsys):
    out = run_json(capsys, ['catalog'])
    assert {v['name'] for v in out['vehicles']} == {'isfahan_metro', 'tehran_metro', 'chr3'}
    assert {'isfahan_fst', 'isfahan_fst_hrf', 'tehran_dff', 'table4_case12',
            'table5_hard'} <= {t['name'] for t in out['tracks']}
    assert {ln['name'] for ln in out['lines']} == {'isfahan_line1', 'isfahan_line1_fst',
                                                   'tehran_line1'}
    assert list(run_json(capsys, ['catalog', 'lines'])) == ['lines']
    assert main(['catalog', 'tracks']) == 0 and 'table4_case01' in capsys.readouterr().out


@pytest.mark.parametrize(('line', 'vehicle', 'seg', 'table7'), [
    ('tehran_line1', 'tehran_metro', 'S11', {30: 1.67, 50: 1.72}),
    ('isfahan_line1', 'isfahan_metro', 'S09', {30: 0.98, 50: 1.02})])
def test_predict_line_reproduces_table7(capsys, line, vehicle, seg, table7):
    for v, published in table7.items():
        out = run_json(capsys, ['predict', '--line', line, '--vehicle', vehicle,
                                '--speed-kmh', str(v)])
        assert {'line', 'vehicle', 'speed_kmh', 'model_version', 'segments',
                'extrapolated'} <= set(out)
        rows = {s['segment_id']: s for s in out['segments']}
        row = rows[seg]
        for key in ('segment_id', 'chainage_start_m', 'chainage_end_m', 'wz_predicted',
                    'extrapolated', 'extrapolation', 'vc_assumed', 'severity'):
            assert key in row
        assert abs(row['wz_predicted'] - published) <= 0.03
        assert row['chainage_end_m'] - row['chainage_start_m'] == 40.0


def test_predict_case_flags_extrapolation(capsys):
    out = run_json(capsys, ['predict', '--track', 'table4_case12', '--vehicle', 'chr3',
                            '--speed-kmh', '140', '--severity', 'high'])
    assert out['extrapolated'] is True and 'speed_kmh=140' in out['extrapolation'][0]
    assert out['vc_assumed'] is False and out['wz_predicted'] > 0
    assert {s['parameter'] for s in out['sensitivities']} >= {'speed_kmh', 'dr_secondary'}
    assert main(['predict', '--track', 'table4_case12', '--vehicle', 'chr3', '--speed-kmh',
                 '140', '--severity', 'high']) == 0
    assert 'EXTRAPOLATED' in capsys.readouterr().out


def test_predict_case_from_an_amplitude(capsys):
    out = run_json(capsys, ['predict', '--track', 'tehran_dff', '--vehicle', 'tehran_metro',
                            '--speed-kmh', '50', '--max-amplitude-mm', '3'])
    assert out['severity'] == 'medium' and out['max_amplitude_mm'] == 3.0


@pytest.mark.parametrize(('argv', 'match'), [
    (['--track', 'nope', '--vehicle', 'chr3', '--speed-kmh', '50', '--severity', 'low'],
     "track 'nope' is not in the catalog"),
    (['--line', 'tehran_line1', '--vehicle', 'nope', '--speed-kmh', '50'],
     "vehicle 'nope' is not in the catalog"),
    (['--track', 'tehran_dff', '--vehicle', 'chr3', '--speed-kmh', '50'],
     '--track needs --severity'),
    (['--line', 'tehran_line1', '--vehicle', 'chr3', '--speed-kmh', '50', '--severity', 'low'],
     '--severity and --max-amplitude-mm go with --track'),
    (['--line', 'tehran_line1', '--vehicle', 'chr3', '--speed-kmh', 'nan'],
     '--speed-kmh=nan must be > 0 and below 1000 km/h'),
    (['--line', 'tehran_line1', '--vehicle', 'chr3', '--speed-kmh', '1e308'],
     '--speed-kmh=1e+308 must be > 0 and below 1000 km/h'),
    (['--line', 'tehran_line1', '--vehicle', 'chr3', '--speed-kmh', '-3'],
     '--speed-kmh=-3.0 must be > 0 and below 1000 km/h'),
    (['--track', 'tehran_dff', '--vehicle', 'chr3', '--speed-kmh', '50',
      '--max-amplitude-mm', '-1'], 'max_amplitude_mm=-1.0'),
])
def test_predict_errors_are_one_line(capsys, argv, match):
    assert main(['predict'] + argv) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: ') and match in err and err.count('\n') == 1


def test_a_bad_catalog_file_is_one_error_line(tmp_path, monkeypatch, capsys):
    (tmp_path / 'vehicles.yaml').write_text('schema: trc_monitor/vehicles/1\nvehicles:\n'
                                            '  a: {description: d, carbody_mass_kg: -1}\n')
    monkeypatch.setenv('TRC_MONITOR_CONFIG', str(tmp_path))
    assert main(['catalog', 'vehicles']) == 2
    err = capsys.readouterr().err
    assert err == (f'error: {tmp_path / "vehicles.yaml"}: vehicles.a.carbody_mass_kg: '
                   '-1 must be > 0\n')
