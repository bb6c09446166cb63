"""The IntEnums of trc_monitor.base.enums have the values of the message constants they mirror."""
import pytest

from trc_monitor.base.enums import (
    AlertLevel,
    AlertReason,
    DiagnosticLevel,
    PredictionSource,
)
from trc_monitor.prediction.table import SOURCES


@pytest.fixture(scope='module')
def msgs():
    """The project's messages (built into the venv by the bootstrap); skipped without rclpy."""
    pytest.importorskip('rclpy')
    return pytest.importorskip('trc_monitor_msgs.msg')


@pytest.fixture(scope='module')
def diag():
    pytest.importorskip('rclpy')
    return pytest.importorskip('diagnostic_msgs.msg')


def _code(value):
    """A message constant as an int (byte constants arrive as bytes)."""
    return value[0] if isinstance(value, bytes) else int(value)


def _constants(msg_cls, prefix=''):
    """Every upper-case constant of a message class whose name starts with ``prefix``."""
    names = [n for n in dir(msg_cls) if n.isupper() and n.startswith(prefix)
             and not n.startswith('_')]
    return {n[len(prefix):]: _code(getattr(msg_cls, n)) for n in names
            if isinstance(getattr(msg_cls, n), (int, bytes))}


def _members(enum_cls, skip=()):
    return {m.name: int(m) for m in enum_cls if m.name not in skip}


def test_prediction_sources_match_comfort_index(msgs):
    assert _constants(msgs.ComfortIndex, 'SOURCE_') == _members(PredictionSource)


def test_prediction_sources_match_segment_prediction(msgs):
    # a SegmentPrediction always carries a prediction, so it has no SOURCE_NONE
    assert _constants(msgs.SegmentPrediction, 'SOURCE_') == _members(PredictionSource, ('NONE',))


def test_refit_has_a_code_of_its_own(msgs):
    assert msgs.ComfortIndex.SOURCE_REFIT == PredictionSource.REFIT == 4
    assert len({int(m) for m in PredictionSource}) == len(PredictionSource)


def test_baseline_has_a_code_of_its_own(msgs):
    assert msgs.ComfortIndex.SOURCE_BASELINE == PredictionSource.BASELINE == 5
    assert msgs.SegmentPrediction.SOURCE_BASELINE == 5


def test_alert_levels_and_reasons_match_comfort_alert(msgs):
    levels = {n: v for n, v in _constants(msgs.ComfortAlert).items()
              if not n.startswith('REASON_')}
    assert levels == _members(AlertLevel)
    assert _constants(msgs.ComfortAlert, 'REASON_') == _members(AlertReason)


def test_diagnostic_levels_match_diagnostic_status(diag):
    assert _constants(diag.DiagnosticStatus) == _members(DiagnosticLevel)


def test_labels_are_what_files_spell():
    assert [m.label for m in PredictionSource] == ['none', 'paper_model', 'table', 'simulation',
                                                   'refit', 'baseline']
    assert PredictionSource.from_label('refit') is PredictionSource.REFIT
    assert SOURCES == ('paper_model', 'table', 'simulation')
    with pytest.raises(ValueError, match="label='paper'"):
        PredictionSource.from_label('paper')


def test_literal_types_spell_the_same_options():
    from typing import get_args

    from trc_monitor.base.enums import PredictionSourceName
    from trc_monitor.base.severity import SEVERITIES, SeverityName
    assert get_args(PredictionSourceName) == tuple(m.label for m in PredictionSource)
    assert get_args(SeverityName) == SEVERITIES == ('low', 'medium', 'high')
