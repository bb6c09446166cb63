"""Every prediction source behind one small interface.

A source answers for (segment, speed, vehicle) with an :class:`Answer` (the predicted W_z, the
spread of ln W_z where the source has one, its source code and version, and whether the speed
lay outside what the source knows), or with None: it has no answer there, and the next source of
a fallback chain is asked. The sources:

- :class:`ModelSource`: a closed form over the segment's track and severity at the speed, the
  paper's TC x VC model (eq. 12-21) or a ``trc study`` refit with the same query;
- :class:`CurveSource`: one segment's W_z against speed, from a prediction table (``trc
  simulate``) or a ``SegmentPrediction`` message (``interaction_sim``);
- :class:`BaselineSource`: a fleet baseline (``trc fleet-baseline``), ln W_z linear in ln V with
  the vehicle's effect and the robust spread.

The monitor's :class:`~trc_monitor.monitor.predictions.PredictionStore` holds one source per
segment and a default source for the rest; nothing here reads a clock or a file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from trc_monitor.base.enums import PredictionSource
from trc_monitor.catalog.lines import Segment
from trc_monitor.catalog.vehicles import Vehicle
from trc_monitor.prediction.baseline import Baseline
from trc_monitor.prediction.cases import Model, predict_case
from trc_monitor.prediction.table import SpeedCurve

#: answers a model source keeps (segment, speed rounded to 1 um/s) before it starts afresh
MODEL_CACHE_SIZE = 4096


@dataclass(frozen=True, kw_only=True)
class Answer:
    """A predicted W_z for one segment at one speed, and where it came from.

    ``source`` is a :class:`~trc_monitor.base.enums.PredictionSource` code; ``extrapolated``:
    the speed (or the segment's parameters) lay outside the source's range; ``spread``: the
    spread of ln W_z [1] (a baseline's robust residual sigma), None where the source has none.
    """

    wz: float
    source: int
    version: str
    extrapolated: bool
    spread: float | None = None


class Source(Protocol):
    """What every prediction source offers the monitor."""

    def answer(self, segment: Segment, speed_mps: float, vehicle_id: str = ''
               ) -> Answer | None:
        """W_z of ``segment`` at ``speed_mps`` for the train ``vehicle_id``, or None."""
        ...


@dataclass(frozen=True, kw_only=True)
class ModelSource:
    """A closed-form model of the paper's query (track, vehicle, speed, severity) for any
    segment: the paper model, or a refit (``source=PredictionSource.REFIT``).

    The vehicle is the catalog entry the model is evaluated for; ``vehicle_id`` of a query is
    not used (the closed forms know vehicle types, not trains).
    """

    vehicle: Vehicle
    model: Model
    version: str
    source: int = PredictionSource.PAPER_MODEL
    _cache: dict[tuple[str, float], Answer] = field(default_factory=dict, repr=False,
                                                    compare=False)

    def answer(self, segment: Segment, speed_mps: float, vehicle_id: str = ''
               ) -> Answer | None:
        """The model at ``speed_mps`` (None at a standstill)."""
        if not speed_mps > 0:
            return None
        key = (segment.segment_id, round(speed_mps, 6))
        hit = self._cache.get(key)
        if hit is None:
            p = predict_case(track=segment.track, vehicle=self.vehicle,
                             speed_kmh=speed_mps * 3.6, severity=segment.severity,
                             model=self.model)
            hit = Answer(wz=p.wz, source=self.source, version=self.version,
                         extrapolated=p.extrapolated)
            if len(self._cache) >= MODEL_CACHE_SIZE:
                self._cache.clear()
            self._cache[key] = hit
        return hit


@dataclass(frozen=True, kw_only=True)
class CurveSource:
    """One segment's W_z against speed (a table row or a ``SegmentPrediction`` message).

    Between the curve's speeds W_z is interpolated linearly; beyond them it is held and the
    answer is flagged extrapolated. A curve of source BASELINE (a baseline sent as a message)
    gives back its spread from ``wz_std = wz (exp(spread) - 1)``.
    """

    curve: SpeedCurve
    source: int
    version: str
    extrapolated: bool = False

    def answer(self, segment: Segment, speed_mps: float, vehicle_id: str = ''
               ) -> Answer | None:
        """The curve at ``speed_mps``."""
        wz, out = self.curve.at(speed_mps)
        spread = None
        if self.source == PredictionSource.BASELINE and wz > 0:
            std = float(np.interp(speed_mps, self.curve.speed_mps, self.curve.wz_std))
            spread = math.log1p(std / wz) if std > 0 else None
        return Answer(wz=wz, source=self.source, version=self.version,
                      extrapolated=out or self.extrapolated, spread=spread)


@dataclass(frozen=True, kw_only=True)
class BaselineSource:
    """A fleet baseline: the segment's normal at this speed for this train's vehicle effect
    (an unknown train gets the fleet average). Segments the baseline did not fit have no
    answer here."""

    baseline: Baseline

    def answer(self, segment: Segment, speed_mps: float, vehicle_id: str = ''
               ) -> Answer | None:
        """The baseline's W_z and spread, or None (a segment it does not hold, no speed)."""
        got = self.baseline.answer(segment.segment_id, speed_mps, vehicle_id)
        if got is None:
            return None
        wz, spread, extrapolated = got
        return Answer(wz=wz, source=PredictionSource.BASELINE, version=self.baseline.version,
                      extrapolated=extrapolated, spread=spread)


def first_answer(sources: tuple[Source, ...], segment: Segment, speed_mps: float,
                 vehicle_id: str = '') -> Answer | None:
    """The answer of the first source in ``sources`` that has one (a fallback chain)."""
    for s in sources:
        got = s.answer(segment, speed_mps, vehicle_id)
        if got is not None:
            return got
    return None
