"""Stable JSON records of predictions, as ``trc predict --json`` prints them.

Scripts and the fleet tools read these keys; add keys, never rename or drop them.
"""
from __future__ import annotations

from typing import Any

from trc_monitor.prediction.cases import SegmentPrediction
from trc_monitor.prediction.model import Prediction, sensitivities
from trc_monitor.prediction.severity import severity_alpha


def prediction_record(p: Prediction) -> dict[str, Any]:
    """The keys every prediction carries, single case or segment."""
    i = p.inputs
    return {
        'wz_predicted': p.wz,
        'extrapolated': p.extrapolated,
        'extrapolation': list(p.extrapolation),
        'tc': p.tc,
        'vc': p.vc,
        'vc_assumed': p.vc_assumed,
        'severity': i.severity.name,
        'alpha': severity_alpha(i.severity),
        'max_amplitude_mm': i.severity.max_amplitude_mm,
        'rail_pad_mn_per_m': i.rail_pad_mn_per_m,
        'resilient_layer_mn_per_m': i.resilient_layer_mn_per_m,
        'speed_kmh': i.speed_kmh,
        'dr_primary': i.dr_primary,
        'dr_secondary': i.dr_secondary,
        'model_version': p.model_version,
        'sensitivities': [{'parameter': s.parameter, 'unit': s.unit, 'value': s.value,
                           'dwz_dparameter': s.derivative, 'elasticity': s.elasticity}
                          for s in sensitivities(i)],
    }


def segment_record(sp: SegmentPrediction) -> dict[str, Any]:
    """One segment of ``trc predict --line`` (also the shape of a prediction table row)."""
    seg = sp.segment
    rec = {'segment_id': seg.segment_id, 'chainage_start_m': seg.start_m,
           'chainage_end_m': seg.end_m, 'track': seg.track.name,
           'severity_source': seg.severity_source, 'speed_limit_kmh': seg.speed_limit_kmh,
           'speed_capped': sp.speed_capped}
    rec.update(prediction_record(sp.prediction))
    return rec
