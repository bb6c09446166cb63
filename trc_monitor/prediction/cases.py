"""The prediction model applied to catalog entries: one case, or every segment of a line."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from trc_monitor.base.severity import Severity
from trc_monitor.base.validate import positive
from trc_monitor.catalog.lines import Line, Segment
from trc_monitor.catalog.tracks import TrackSystem
from trc_monitor.catalog.vehicles import Vehicle
from trc_monitor.prediction.model import Prediction, PredictionInputs, predict


def case_inputs(*, track: TrackSystem, vehicle: Vehicle, speed_kmh: float,
                severity: Severity) -> PredictionInputs:
    """Eq. 14 inputs from a track and a vehicle; VC = 1 when the vehicle's damping is unknown."""
    drs = vehicle.damping_ratios()
    return PredictionInputs(rail_pad_mn_per_m=track.rail_pad_mn_per_m,
                            resilient_layer_mn_per_m=track.resilient_layer_mn_per_m,
                            speed_kmh=speed_kmh, severity=severity,
                            dr_primary=None if drs is None else drs[0],
                            dr_secondary=None if drs is None else drs[1])


Model = Callable[[PredictionInputs], Prediction]


def predict_case(*, track: TrackSystem, vehicle: Vehicle, speed_kmh: float,
                 severity: Severity, model: Model = predict) -> Prediction:
    """The predicted W_z of one track, vehicle, speed and severity.

    ``model`` is the paper's (default) or another with the same query, e.g. a refit of
    ``trc study`` (:func:`trc_monitor.prediction.refit.load_refit`).
    """
    return model(case_inputs(track=track, vehicle=vehicle, speed_kmh=speed_kmh,
                             severity=severity))


@dataclass(frozen=True, kw_only=True)
class SegmentPrediction:
    """The prediction for one segment of a line at one running speed."""

    segment: Segment
    speed_kmh: float          # the speed used: the running speed, capped by the speed limit
    speed_capped: bool
    prediction: Prediction


def predict_line(*, line: Line, vehicle: Vehicle, speed_kmh: float,
                 model: Model = predict) -> list[SegmentPrediction]:
    """Predict every segment of ``line`` for ``vehicle`` running at ``speed_kmh``.

    Where a segment has a speed limit below the running speed the train runs at the limit, so the
    limit is used and ``speed_capped`` says so.
    """
    v = positive('speed_kmh', speed_kmh)
    out = []
    for seg in line.segments:
        used = v if seg.speed_limit_kmh is None else min(v, seg.speed_limit_kmh)
        out.append(SegmentPrediction(
            segment=seg, speed_kmh=used, speed_capped=used < v,
            prediction=predict_case(track=seg.track, vehicle=vehicle, speed_kmh=used,
                                    severity=seg.severity, model=model)))
    return out
