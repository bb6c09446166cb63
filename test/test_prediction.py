"""The prediction model (paper eq. 12-21): Table 7, the reference vehicle, trends and flags."""
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from trc_monitor.base.errors import InputError
from trc_monitor.base.severity import severity_from_amplitude, severity_from_class
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.tracks import get_track
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.prediction.cases import predict_case, predict_line
from trc_monitor.prediction.model import (
    PredictionInputs,
    predict,
    sensitivities,
    vehicle_coefficient,
)

# Paper Table 7, "prediction model" column, for the segment with the largest amplitude.
TABLE7 = {('tehran_line1', 'tehran_metro', 'S11', 30): 1.67,
          ('tehran_line1', 'tehran_metro', 'S11', 50): 1.72,
          ('isfahan_line1', 'isfahan_metro', 'S09', 30): 0.98,
          ('isfahan_line1', 'isfahan_metro', 'S09', 50): 1.02}


@pytest.mark.parametrize(('case', 'published'), TABLE7.items(), ids=str)
def test_table7_prediction_column_within_003(case, published):
    line, vehicle, seg_id, v = case
    preds = predict_line(line=get_line(line), vehicle=get_vehicle(vehicle), speed_kmh=v)
    (sp,) = [p for p in preds if p.segment.segment_id == seg_id]
    assert abs(sp.prediction.wz - published) <= 0.03
    # Table 6 gives no damping, so VC is the reference's 1 and the output says it was assumed.
    assert sp.prediction.vc == 1.0 and sp.prediction.vc_assumed
    assert not sp.prediction.extrapolated


def test_table6_inputs_reach_the_model_in_mn_per_m():
    # Table 6: Tehran rail pad 120, resilient layer 900; Isfahan 15.6 and 14.5 (MN/m).
    assert get_track('tehran_dff').rail_pad_mn_per_m == pytest.approx(120.0)
    assert get_track('tehran_dff').resilient_layer_mn_per_m == pytest.approx(900.0)
    assert get_track('isfahan_fst_hrf').rail_pad_mn_per_m == pytest.approx(15.6)
    assert get_track('isfahan_fst_hrf').resilient_layer_mn_per_m == pytest.approx(14.5)
    # §6: Tehran's 3 mm is medium, Isfahan's 0.6 mm is low.
    assert get_line('tehran_line1').segment_at(420.0).severity.name == 'medium'
    assert get_line('isfahan_line1').segment_at(12700.0).severity.name == 'low'


def test_vc_is_one_at_the_chr3_reference():
    # With phi = 0, eq. 17-18 leave only their intercepts: (1 - 0.0633 %)(1 + 0.073 %).
    expected = (1 - 0.0633 / 100) * (1 + 0.073 / 100)
    assert vehicle_coefficient(dr_primary=1.23, dr_secondary=0.67) == pytest.approx(expected,
                                                                                    rel=1e-12)
    assert abs(expected - 1.0) < 2e-4
    dr_p, dr_s = get_vehicle('chr3').damping_ratios()
    assert dr_p == pytest.approx(1.23, abs=1e-6) and dr_s == pytest.approx(0.67, abs=1e-6)


def test_removing_secondary_damping_costs_comfort():
    # Physics: an undamped secondary suspension leaves the carbody bounce resonance undamped.
    # The paper: secondary damping changes TRC by up to 45 %. With phi = DR/DR_ref - 1 (the
    # Figure 18 axes) DR_S = 0 lands there; the eq. 20 sign would make it almost harmless.
    vc0 = vehicle_coefficient(dr_primary=1.23, dr_secondary=0.0)
    assert 0.30 < vc0 - 1.0 <= 0.45
    # eq. 18 by hand at phi_S = -100: -0.9 - 2 + 2 + 10 + 19 + 10.74 + 0.073 percent
    f_s = (-0.9 - 2.0 + 2.0 + 10.0 + 19.0 + 10.74 + 0.073) / 100
    assert vc0 == pytest.approx((1 - 0.000633) * (1 + f_s), rel=1e-9)


def _inputs(**kw):
    base = dict(rail_pad_mn_per_m=150.0, resilient_layer_mn_per_m=200.0, speed_kmh=60.0,
                severity=severity_from_class('high'))
    base.update(kw)
    return PredictionInputs(**base)


speeds = st.floats(10.0, 100.0)
pads = st.floats(15.0, 500.0)
layers = st.floats(5.0, 5000.0)


@given(v=speeds, dv=st.floats(0.5, 50.0), krp=pads, krl=layers)
def test_trc_rises_with_speed(v, dv, krp, krl):
    lo = predict(_inputs(speed_kmh=v, rail_pad_mn_per_m=krp, resilient_layer_mn_per_m=krl))
    hi = predict(_inputs(speed_kmh=v + dv, rail_pad_mn_per_m=krp, resilient_layer_mn_per_m=krl))
    assert hi.wz > lo.wz


@given(v=speeds, krp=pads, factor=st.floats(1.05, 10.0), krl=layers)
def test_trc_rises_with_pad_and_layer_stiffness(v, krp, factor, krl):
    ref = predict(_inputs(speed_kmh=v, rail_pad_mn_per_m=krp, resilient_layer_mn_per_m=krl)).wz
    stiffer_pad = predict(_inputs(speed_kmh=v, rail_pad_mn_per_m=krp * factor,
                                  resilient_layer_mn_per_m=krl)).wz
    stiffer_layer = predict(_inputs(speed_kmh=v, rail_pad_mn_per_m=krp,
                                    resilient_layer_mn_per_m=krl * factor)).wz
    assert stiffer_pad > ref and stiffer_layer > ref


@given(v=speeds, krp=pads, krl=layers)
def test_severity_ratios_are_the_alpha_ratios(v, krp, krl):
    wz = {s: predict(_inputs(speed_kmh=v, rail_pad_mn_per_m=krp, resilient_layer_mn_per_m=krl,
                             severity=severity_from_class(s))).wz
          for s in ('low', 'medium', 'high')}
    assert wz['medium'] / wz['high'] == pytest.approx(0.68, rel=1e-12)
    assert wz['low'] / wz['high'] == pytest.approx(0.42, rel=1e-12)


@pytest.mark.parametrize(('kw', 'word'), [
    ({'speed_kmh': 9.9}, 'speed_kmh=9.9'), ({'speed_kmh': 120.0}, 'speed_kmh=120'),
    ({'rail_pad_mn_per_m': 10.0}, 'rail_pad_mn_per_m=10'),
    ({'rail_pad_mn_per_m': 600.0}, 'rail_pad_mn_per_m=600'),
    ({'resilient_layer_mn_per_m': 4.0}, 'resilient_layer_mn_per_m=4'),
    ({'resilient_layer_mn_per_m': 6000.0}, 'resilient_layer_mn_per_m=6000'),
    ({'dr_primary': 3.0, 'dr_secondary': 0.67}, 'phi_primary_pct'),
    ({'dr_primary': 1.23, 'dr_secondary': 1.5}, 'phi_secondary_pct'),
    ({'severity': severity_from_amplitude(12.0)}, 'max_amplitude_mm=12'),
])
def test_outside_the_fitted_range_is_flagged_and_still_answered(kw, word):
    p = predict(_inputs(**kw))
    assert p.extrapolated and any(word in r for r in p.extrapolation)
    assert math.isfinite(p.wz) and p.wz > 0


@pytest.mark.parametrize('kw', [{'speed_kmh': 10.0}, {'speed_kmh': 100.0},
                                {'rail_pad_mn_per_m': 15.0}, {'rail_pad_mn_per_m': 500.0},
                                {'resilient_layer_mn_per_m': 5.0},
                                {'resilient_layer_mn_per_m': 5000.0},
                                {'dr_primary': 0.0, 'dr_secondary': 1.34}])
def test_the_fitted_range_edges_are_inside(kw):
    assert predict(_inputs(**kw)).extrapolation == ()


@pytest.mark.parametrize('kw', [{}, {'dr_primary': 1.0, 'dr_secondary': 0.5}])
def test_sensitivities_match_a_central_difference(kw):
    inputs = _inputs(**kw)
    for s in sensitivities(inputs):
        h = 1e-5 * s.value
        up = predict(_inputs(**{**kw, s.parameter: s.value + h})).wz
        down = predict(_inputs(**{**kw, s.parameter: s.value - h})).wz
        assert s.derivative == pytest.approx((up - down) / (2 * h), rel=1e-5, abs=1e-9)


@pytest.mark.parametrize(('amp', 'name', 'beyond'), [
    (0.0, 'low', False), (0.6, 'low', False), (2.0, 'low', False), (2.01, 'medium', False),
    (3.0, 'medium', False), (5.0, 'medium', False), (9.0, 'high', False), (9.5, 'high', True)])
def test_severity_thresholds_of_the_paper(amp, name, beyond):
    s = severity_from_amplitude(amp)
    assert (s.name, s.beyond_fit) == (name, beyond)


@pytest.mark.parametrize('bad', [-1.0, math.nan, math.inf, 'x'])
def test_bad_amplitude_is_named(bad):
    with pytest.raises(InputError, match='max_amplitude_mm'):
        severity_from_amplitude(bad)


def test_bad_model_inputs_are_named():
    with pytest.raises(InputError, match='speed_kmh=-5'):
        _inputs(speed_kmh=-5.0)
    with pytest.raises(InputError, match='dr_secondary=None'):
        _inputs(dr_primary=1.0)
    with pytest.raises(InputError, match='severity'):
        severity_from_class('extreme')
    with pytest.raises(InputError, match='dr_primary=-0.1'):
        vehicle_coefficient(dr_primary=-0.1, dr_secondary=0.67)


def test_a_speed_limit_caps_the_running_speed(tmp_path):
    from trc_monitor.catalog.lines import load_lines
    (tmp_path / 'lines.yaml').write_text(
        'schema: trc_monitor/lines/1\nlines:\n  l:\n    description: d\n    segments:\n'
        '      - {id: A, start_m: 0, end_m: 40, track: tehran_dff, severity: medium,'
        ' speed_limit_kmh: 40}\n')
    line = load_lines(tmp_path / 'lines.yaml')['l']
    (sp,) = predict_line(line=line, vehicle=get_vehicle('tehran_metro'), speed_kmh=80.0)
    direct = predict_case(track=get_track('tehran_dff'), vehicle=get_vehicle('tehran_metro'),
                          speed_kmh=40.0, severity=severity_from_class('medium'))
    assert sp.speed_capped and sp.speed_kmh == 40.0 and sp.prediction.wz == direct.wz
