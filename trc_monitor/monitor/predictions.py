"""What the monitor compares against: one prediction source per segment, the last one wins.

The sources themselves (and their one interface) are in :mod:`trc_monitor.prediction.sources`.

Sources: the paper model (computed at the current speed), a prediction table file, a fleet
baseline (:mod:`trc_monitor.prediction.baseline`), or ``SegmentPrediction`` messages from the
offline node. A fallback chain is the sources applied last-first: the first source of the chain
is applied last, so it wins wherever it has an answer and the others answer the rest. Each
look-up says where its number came from, and a baseline's also its spread.
"""
from __future__ import annotations

from trc_monitor.base.enums import PredictionSource
from trc_monitor.catalog.lines import Line, Segment
from trc_monitor.catalog.vehicles import Vehicle
from trc_monitor.prediction.baseline import Baseline
from trc_monitor.prediction.cases import Model
from trc_monitor.prediction.model import MODEL_VERSION, predict
from trc_monitor.prediction.sources import (
    Answer,
    BaselineSource,
    CurveSource,
    ModelSource,
    Source,
)
from trc_monitor.prediction.table import PredictionTable, SpeedCurve

SOURCE_NONE, SOURCE_PAPER_MODEL, SOURCE_TABLE, SOURCE_SIMULATION, SOURCE_REFIT = tuple(
    PredictionSource)[:5]
SOURCE_BASELINE = PredictionSource.BASELINE
SOURCE_CODES: dict[str, int] = {s.label: s for s in PredictionSource if s is not SOURCE_NONE}
SOURCE_NAMES = {code: name for name, code in SOURCE_CODES.items()}


#: a look-up of the store is a source's answer (trc_monitor.prediction.sources)
Lookup = Answer


class PredictionStore:
    """Per-segment predictions of one line: one source per segment, a default for the rest.

    Every source is a :class:`~trc_monitor.prediction.sources.Source`; the store only keeps
    which one answers where (the last one set for a segment wins) and the train's id, for a
    baseline's vehicle effect.
    """

    def __init__(self, line: Line) -> None:
        self.line = line
        self._by_id: dict[str, Segment] = {s.segment_id: s for s in line.segments}
        self._default: Source | None = None
        self._segments: dict[str, Source] = {}
        self._vehicle_id = ''

    @property
    def configured(self) -> bool:
        """Whether any source (the paper model, a table, a message) is set."""
        return self._default is not None or bool(self._segments)

    def use_paper_model(self, vehicle: Vehicle, *, model: Model | None = None,
                        version: str | None = None, source: int = SOURCE_PAPER_MODEL) -> None:
        """Every segment from the paper model (later tables or messages override per segment).

        ``model``/``version``/``source``: another model with the paper's query, e.g. a
        ``trc study`` refit (``source=SOURCE_REFIT``).
        """
        self._default = ModelSource(vehicle=vehicle, model=predict if model is None else model,
                                    version=MODEL_VERSION if version is None else version,
                                    source=source)
        self._segments.clear()

    def set_curve(self, segment_id: str, curve: SpeedCurve, *, source: int, version: str,
                  extrapolated: bool = False) -> bool:
        """One segment's curve from a table or a message; False when the line has no such id."""
        if segment_id not in self._by_id:
            return False
        self._segments[segment_id] = CurveSource(curve=curve, source=source, version=version,
                                                 extrapolated=extrapolated)
        return True

    def load_baseline(self, baseline: Baseline, *, vehicle_id: str = '') -> list[str]:
        """Apply a fleet baseline (its segments only; ``baseline.fallback`` ones keep the source
        below); ``vehicle_id``: the train, for its vehicle effect (unknown: the fleet average).
        Returns the segment ids it holds that the line does not have."""
        self._vehicle_id = vehicle_id
        src = BaselineSource(baseline=baseline)
        for seg_id in baseline.segments:
            if seg_id in self._by_id:
                self._segments[seg_id] = src
        return [s for s in baseline.segments if s not in self._by_id]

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
        seg = self._by_id.get(segment_id)
        if seg is None:
            return None
        src = self._segments.get(segment_id, self._default)
        return None if src is None else src.answer(seg, speed_mps, self._vehicle_id)
