"""What the monitor compares against: one prediction source per segment, the last one wins.

Sources: the paper model (computed at the current speed), a prediction table file, a fleet
baseline (:mod:`trc_monitor.prediction.baseline`), or ``SegmentPrediction`` messages from the
offline node. A fallback chain is the sources applied last-first: the first source of the chain
is applied last, so it wins wherever it has an answer and the others answer the rest. Each
look-up says where its number came from, and a baseline's also its spread.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from trc_monitor.base.enums import PredictionSource
from trc_monitor.catalog.lines import Line
from trc_monitor.catalog.vehicles import Vehicle
from trc_monitor.prediction.baseline import Baseline, SegmentBaseline
from trc_monitor.prediction.cases import Model, predict_case
from trc_monitor.prediction.model import MODEL_VERSION, predict
from trc_monitor.prediction.table import PredictionTable, SpeedCurve

SOURCE_NONE, SOURCE_PAPER_MODEL, SOURCE_TABLE, SOURCE_SIMULATION, SOURCE_REFIT = tuple(
    PredictionSource)[:5]
SOURCE_BASELINE = PredictionSource.BASELINE
SOURCE_CODES: dict[str, int] = {s.label: s for s in PredictionSource if s is not SOURCE_NONE}
SOURCE_NAMES = {code: name for name, code in SOURCE_CODES.items()}


@dataclass(frozen=True, kw_only=True)
class Lookup:
    """A predicted W_z for one segment at one speed.

    Its source code, version and whether the speed lay outside the source's range.
    """

    wz: float
    source: int
    version: str
    extrapolated: bool
    #: spread of ln W_z [1] (a baseline's robust residual sigma); None: the source has none
    spread: float | None = None


@dataclass(frozen=True)
class _Curve:
    curve: SpeedCurve
    source: int
    version: str
    extrapolated: bool


@dataclass(frozen=True)
class _Normal:
    seg: SegmentBaseline
    vehicle_effect: float
    version: str


class PredictionStore:
    """Per-segment predictions of one line."""

    def __init__(self, line: Line) -> None:
        self.line = line
        self._paper: Vehicle | None = None
        self._model: Model = predict
        self._version = MODEL_VERSION
        self._source: int = SOURCE_PAPER_MODEL
        self._curves: dict[str, _Curve | _Normal] = {}
        self._paper_cache: dict[tuple[str, float], Lookup] = {}

    @property
    def configured(self) -> bool:
        """Whether any source (the paper model, a table, a message) is set."""
        return self._paper is not None or bool(self._curves)

    def use_paper_model(self, vehicle: Vehicle, *, model: Model | None = None,
                        version: str | None = None, source: int = SOURCE_PAPER_MODEL) -> None:
        """Every segment from the paper model (later tables or messages override per segment).

        ``model``/``version``/``source``: another model with the paper's query, e.g. a
        ``trc study`` refit (``source=SOURCE_REFIT``).
        """
        self._paper = vehicle
        self._model = predict if model is None else model
        self._version = MODEL_VERSION if version is None else version
        self._source = source
        self._curves.clear()
        self._paper_cache.clear()

    def set_curve(self, segment_id: str, curve: SpeedCurve, *, source: int, version: str,
                  extrapolated: bool = False) -> bool:
        """One segment's curve from a table or a message; False when the line has no such id."""
        if all(s.segment_id != segment_id for s in self.line.segments):
            return False
        self._curves[segment_id] = _Curve(curve, source, version, extrapolated)
        return True

    def load_baseline(self, baseline: Baseline, *, vehicle_id: str = '') -> list[str]:
        """Apply a fleet baseline (its segments only; ``baseline.fallback`` ones keep the source
        below); ``vehicle_id``: the train, for its vehicle effect (unknown: the fleet average).
        Returns the segment ids it holds that the line does not have."""
        ids = {s.segment_id for s in self.line.segments}
        effect = baseline.vehicles.get(vehicle_id, 0.0)
        for seg_id, seg in baseline.segments.items():
            if seg_id in ids:
                self._curves[seg_id] = _Normal(seg, effect, baseline.version)
        return [s for s in baseline.segments if s not in ids]

    def load_table(self, table: PredictionTable) -> list[str]:
        """Apply a table; return the segment ids it holds that the line does not have."""
        code = SOURCE_CODES.get(table.source, SOURCE_TABLE)
        if code == SOURCE_PAPER_MODEL:
            code = SOURCE_TABLE
        return [seg for seg, c in table.curves.items()
                if not self.set_curve(seg, c, source=code, version=table.model_version)]

    def lookup(self, segment_id: str, speed_mps: float | None) -> Lookup | None:
        """The prediction of ``segment_id`` at ``speed_mps``, or None."""
        if not segment_id or speed_mps is None:
            return None
        c = self._curves.get(segment_id)
        if type(c) is _Normal:
            if not speed_mps > 0:
                return None
            b = c.seg
            wz = math.exp(b.ln_wz_ref + c.vehicle_effect
                          + b.speed_exponent * math.log(speed_mps / b.speed_ref_mps))
            return Lookup(wz=wz, source=SOURCE_BASELINE, version=c.version,
                          extrapolated=b.extrapolated(speed_mps),
                          spread=b.spread)
        if type(c) is _Curve:
            wz, out = c.curve.at(speed_mps)
            spread = None
            if c.source == SOURCE_BASELINE and wz > 0:   # a baseline sent as SegmentPrediction
                std = float(np.interp(speed_mps, c.curve.speed_mps, c.curve.wz_std))
                spread = math.log1p(std / wz) if std > 0 else None
            return Lookup(wz=wz, source=c.source, version=c.version,
                          extrapolated=out or c.extrapolated, spread=spread)
        if self._paper is None or speed_mps <= 0:
            return None
        key = (segment_id, round(speed_mps, 6))
        hit = self._paper_cache.get(key)
        if hit is None:
            seg = next((s for s in self.line.segments if s.segment_id == segment_id), None)
            if seg is None:
                return None
            p = predict_case(track=seg.track, vehicle=self._paper, speed_kmh=speed_mps * 3.6,
                             severity=seg.severity, model=self._model)
            hit = Lookup(wz=p.wz, source=self._source, version=self._version,
                         extrapolated=p.extrapolated)
            if len(self._paper_cache) > 4096:
                self._paper_cache.clear()
            self._paper_cache[key] = hit
        return hit
