"""Integer codes and string options shared by the core, the messages and the reports.

Each :class:`~enum.IntEnum` here has the values of the message constants it stands for
(``msg_defs/msg/*.msg`` and ``diagnostic_msgs/DiagnosticStatus``); ``test/test_enums.py`` keeps
them in step. The ``label`` of a member is the lower-case string that configuration files, JSON
reports and prediction tables spell.
"""
from __future__ import annotations

from enum import IntEnum
from typing import Literal


class _Labelled(IntEnum):
    @property
    def label(self) -> str:
        """The member's name in lower case, as files and reports spell it."""
        return self.name.lower()


class PredictionSource(_Labelled):
    """Where a predicted W_z came from (``ComfortIndex.SOURCE_*``, ``SegmentPrediction``).

    ``PAPER_MODEL`` is the TC x VC model of Sadeghi et al. (eq. 14), ``REFIT`` the same query
    answered by a ``trc study`` refit (:mod:`trc_monitor.prediction.refit`), ``TABLE`` a
    prediction table file and ``SIMULATION`` the interaction model.
    """

    NONE = 0
    PAPER_MODEL = 1
    TABLE = 2
    SIMULATION = 3
    REFIT = 4
    BASELINE = 5

    @classmethod
    def from_label(cls, label: str) -> PredictionSource:
        """The member whose :attr:`label` is ``label`` (``'paper_model'``, ``'refit'``, ...).

        Raises
        ------
        ValueError
            When no member has that label; the message names it and the labels there are.
        """
        for m in cls:
            if m.label == label:
                return m
        raise ValueError(f'{label=!r} must be one of '
                         + ', '.join(repr(m.label) for m in cls))


#: The prediction sources as strings (the labels of :class:`PredictionSource`).
PredictionSourceName = Literal['none', 'paper_model', 'table', 'simulation', 'refit',
                               'baseline']

# String options: each tuple of allowed values elsewhere is ``typing.get_args`` of one of these.
#: a signed sensor axis (``vertical_axis``)
Axis = Literal['+x', '-x', '+y', '-y', '+z', '-z']
#: a signed sensor axis or ``'none'`` (``lateral_axis``)
LateralAxis = Literal['+x', '-x', '+y', '-y', '+z', '-z', 'none']
#: the direction of a Sperling / EN 12299 weighting
Direction = Literal['vertical', 'lateral']
#: how a window is detrended before its spectrum
Detrend = Literal['linear', 'constant']
#: how a bag's messages are decoded (``trc replay --decoder``)
Decoder = Literal['fast', 'rosbags']
#: where chainage comes from (``chainage_source``)
ChainageSource = Literal['pose_x', 'speed']
#: the rclpy executor a node spins on (``executor``)
ExecutorKind = Literal['events', 'single']


class AlertLevel(_Labelled):
    """Severity of a comfort alert (``ComfortAlert.OK/WARN/ERROR``)."""

    OK = 0
    WARN = 1
    ERROR = 2


class AlertReason(_Labelled):
    """Why an alert was raised (``ComfortAlert.REASON_*``)."""

    ABSOLUTE_LIMIT = 1      # rolling W_z above a Sperling limit
    ABOVE_PREDICTION = 2    # a segment's measured W_z above prediction by a margin
    SENSOR_FAULT = 3        # stuck, misaligned or non-finite accelerometer data
    DATA_LOSS = 4           # windows invalid because samples were missing


class DiagnosticLevel(_Labelled):
    """Level of a ``/diagnostics`` status (``diagnostic_msgs/DiagnosticStatus``)."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


class DecodeStatus(_Labelled):
    """Outcome of decoding one CDR message (:mod:`trc_monitor.storage.cdr`)."""

    OK = 0
    SHORT = 1               # shorter than its fixed layout
    ENCAPSULATION = 2       # not a CDR encapsulation this decoder reads
