"""The prediction sources behind one interface (prediction/sources.py) and the store on them.

Expected values: the paper's Table 7 (Tehran S11 at 30 km/h, 1.67; the model gives 1.665),
linear interpolation between two curve points, and the closed form of a baseline,
W_z = exp(a + b ln(V / V_ref) + vehicle effect).
"""
import math

import pytest

from trc_monitor.base.enums import PredictionSource
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.monitor.predictions import PredictionStore
from trc_monitor.prediction.baseline import Baseline, SegmentBaseline
from trc_monitor.prediction.model import MODEL_VERSION, predict
from trc_monitor.prediction.sources import (
    BaselineSource,
    CurveSource,
    ModelSource,
    Source,
    first_answer,
)
from trc_monitor.prediction.table import SpeedCurve

LINE = get_line('tehran_line1')
S11 = next(s for s in LINE.segments if s.segment_id == 'S11')
S01 = LINE.segments[0]


def baseline(**seg):
    b = SegmentBaseline(segment_id='S11', ln_wz_ref=math.log(1.5), speed_ref_mps=10.0,
                        speed_exponent=0.4, spread=0.05, n=50, speed_min_mps=8.0,
                        speed_max_mps=14.0)
    return Baseline(line='tehran_line1', version='fleet/2026-12', segments={'S11': b},
                    vehicles={'car7': math.log(1.1)})


def test_the_paper_model_source_answers_table_7():
    src: Source = ModelSource(vehicle=get_vehicle('tehran_metro'), model=predict,
                              version=MODEL_VERSION)
    a = src.answer(S11, 30 / 3.6)
    assert a.wz == pytest.approx(1.67, abs=0.006)          # paper Table 7, S11 at 30 km/h
    assert a.source == PredictionSource.PAPER_MODEL and a.spread is None
    assert src.answer(S11, 0.0) is None                    # a standing train has no W_z


def test_a_curve_source_interpolates_and_flags_beyond_its_speeds():
    curve = SpeedCurve(speed_mps=(10.0, 20.0), wz_mean=(1.0, 2.0), wz_std=(0.0, 0.0),
                       seeds=(3, 3))
    src: Source = CurveSource(curve=curve, source=PredictionSource.SIMULATION, version='sim/1')
    mid = src.answer(S01, 15.0)
    assert mid.wz == pytest.approx(1.5) and not mid.extrapolated
    far = src.answer(S01, 25.0)
    assert far.wz == pytest.approx(2.0) and far.extrapolated


def test_a_baseline_source_is_the_closed_form_with_the_vehicle_effect():
    src: Source = BaselineSource(baseline=baseline())
    a = src.answer(S11, 12.0, 'car7')
    want = math.exp(math.log(1.5) + 0.4 * math.log(12.0 / 10.0) + math.log(1.1))
    assert a.wz == pytest.approx(want, rel=1e-12)
    assert a.spread == 0.05 and a.source == PredictionSource.BASELINE and not a.extrapolated
    unknown = src.answer(S11, 12.0, 'car99')           # an unknown train: the fleet average
    assert unknown.wz == pytest.approx(want / 1.1, rel=1e-12)
    assert src.answer(S11, 20.0).extrapolated          # above the speeds the fit saw
    assert src.answer(S01, 12.0) is None               # a segment it did not fit


def test_a_chain_takes_the_first_source_with_an_answer():
    paper = ModelSource(vehicle=get_vehicle('tehran_metro'), model=predict,
                        version=MODEL_VERSION)
    chain = (BaselineSource(baseline=baseline()), paper)
    assert first_answer(chain, S11, 12.0).source == PredictionSource.BASELINE
    assert first_answer(chain, S01, 12.0).source == PredictionSource.PAPER_MODEL
    assert first_answer(chain, S01, 0.0) is None


def test_the_store_asks_the_segment_source_then_the_default():
    store = PredictionStore(LINE)
    assert store.lookup('S11', 12.0) is None and not store.configured
    store.use_paper_model(get_vehicle('tehran_metro'))
    paper = store.lookup('S11', 30 / 3.6)
    assert paper.wz == pytest.approx(1.67, abs=0.006)
    assert store.load_baseline(baseline(), vehicle_id='car7') == []
    got = store.lookup('S11', 12.0)
    assert got.source == PredictionSource.BASELINE
    assert got.wz == pytest.approx(
        math.exp(math.log(1.5) + 0.4 * math.log(1.2) + math.log(1.1)), rel=1e-12)
    assert store.lookup('S01', 12.0).source == PredictionSource.PAPER_MODEL
    assert store.lookup('S99', 12.0) is None            # not a segment of the line
