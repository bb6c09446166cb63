"""A refitted prediction model (``refit.json`` of ``trc study``) as a prediction source.

It answers the same query as the paper's model (:class:`PredictionInputs`). TC comes from
the chosen refitted form, and VC from the paper's eq. 17-21: the vehicle refit of a damping
study is reported, but it is not used here. Every answer carries the refit's validity range
as extrapolation flags. The version string names the study and the form, so a prediction is
never mistaken for the paper's own.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from trc_monitor.errors import CatalogError
from trc_monitor.prediction.model import (
    Prediction,
    PredictionInputs,
    extrapolation_reasons,
    vehicle_coefficient,
)
from trc_monitor.prediction.severity import SEVERITIES
from trc_monitor.resources import JSON_MAX_BYTES, read_bounded_text
from trc_monitor.study.fit import FORMS, LOGLIN_NAMES, PAPER_NAMES, Data, predict_form

REFIT_FORMAT = 'trc_monitor/refit-model/1'


@dataclass(frozen=True, kw_only=True)
class RefitModel:
    form: str
    params: tuple[float, ...]
    ranges: dict[str, tuple[float, float]]
    version: str

    def predict(self, inputs: PredictionInputs) -> Prediction:
        d = Data(v=np.array([inputs.speed_kmh]), krp=np.array([inputs.rail_pad_mn_per_m]),
                 krl=np.array([inputs.resilient_layer_mn_per_m]), ksg=np.array([math.nan]),
                 sev=np.array([SEVERITIES.index(inputs.severity.name)]), wz=np.zeros(1))
        tc = float(predict_form(self.form, np.array(self.params), d)[0])
        if inputs.dr_primary is None or inputs.dr_secondary is None:
            vc, assumed = 1.0, True
        else:
            vc = vehicle_coefficient(dr_primary=inputs.dr_primary,
                                     dr_secondary=inputs.dr_secondary)
            assumed = False
        reasons = [r for r in extrapolation_reasons(inputs)
                   if not r.startswith(('speed_kmh', 'rail_pad', 'resilient'))]
        for key, value in (('speed_kmh', inputs.speed_kmh),
                           ('rail_pad_mn_per_m', inputs.rail_pad_mn_per_m),
                           ('resilient_layer_mn_per_m', inputs.resilient_layer_mn_per_m)):
            lo, hi = self.ranges[key]
            if not lo <= value <= hi:
                reasons.append(f"{key}={value:g} outside the refit's {lo:g}-{hi:g}")
        return Prediction(wz=tc * vc, tc=tc, vc=vc, vc_assumed=assumed,
                          extrapolation=tuple(reasons), inputs=inputs,
                          model_version=self.version)


def load_refit(path: str | Path) -> RefitModel:
    """Read ``refit.json``; errors name the file."""
    p = Path(path)
    try:
        doc: Any = json.loads(read_bounded_text(p, JSON_MAX_BYTES))
    except (OSError, ValueError) as err:
        raise CatalogError(f'{p}: not a readable refit model: {err}') from err
    if not isinstance(doc, dict) or doc.get('format') != REFIT_FORMAT:
        raise CatalogError(f'{p}: format must be {REFIT_FORMAT!r}')
    form = doc.get('chosen')
    if form not in FORMS:
        raise CatalogError(f'{p}: chosen={form!r} must be one of {", ".join(FORMS)}')
    try:
        names = PAPER_NAMES if form == 'paper' else LOGLIN_NAMES
        params = tuple(float(doc['fits'][form]['params'][k]) for k in names)
        ranges = {k: (float(v[0]), float(v[1])) for k, v in doc['ranges'].items()}
        for k in ('speed_kmh', 'rail_pad_mn_per_m', 'resilient_layer_mn_per_m'):
            _ = ranges[k]
    except (KeyError, TypeError, ValueError, IndexError) as err:
        raise CatalogError(f'{p}: incomplete refit model: {err!r}') from err
    return RefitModel(form=form, params=params, ranges=ranges,
                      version=f'refit/{doc.get("study", "?")}/{form} '
                      f'({doc.get("interaction_model", "?")})')


__all__ = ['RefitModel', 'load_refit']
