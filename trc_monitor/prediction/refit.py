"""A refitted prediction model (``refit.json`` of ``trc study``) as a prediction source.

It answers the same query as the paper's model (:class:`PredictionInputs`). TC comes from
the chosen refitted form, and VC from the paper's eq. 17-21: the vehicle refit of a damping
study is reported, but it is not used here. Every answer carries the refit's validity range
as extrapolation flags. The version string names the study and the form, so a prediction is
never mistaken for the paper's own; the monitor publishes it with the source code
:attr:`~trc_monitor.base.enums.PredictionSource.REFIT`.

The two forms (fitted in :mod:`trc_monitor.app.study.fit`), with V in km/h and K in MN/m:

* ``'paper'``, eq. 16 with free coefficients: ``W = s_sev [exp(b0 + b1 ln V) + (b2 + b3
  sqrt K_RP)^2 + sqrt(b4 + b5 sqrt K_RL)]``, ``s_high = 1``;
* ``'loglinear'``: ``ln W = c_sev + c_speed ln V + c_pad ln K_RP + c_layer ln K_RL``.

This module evaluates them and reads ``refit.json``; it needs neither the simulator nor Dask.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.errors import CatalogError
from trc_monitor.base.resources import JSON_MAX_BYTES, read_bounded_text
from trc_monitor.base.severity import SEVERITIES
from trc_monitor.prediction.model import (
    Prediction,
    PredictionInputs,
    extrapolation_reasons,
    vehicle_coefficient,
)

REFIT_FORMAT = 'trc_monitor/refit-model/1'
FORMS = ('paper', 'loglinear')
PAPER_NAMES = ('s_low', 's_medium', 'b0', 'b1', 'b2', 'b3', 'b4', 'b5')
LOGLIN_NAMES = ('c_low', 'c_medium', 'c_high', 'c_speed', 'c_pad', 'c_layer')


@dataclass(frozen=True, kw_only=True)
class Data:
    """Cells as arrays: speed km/h, pad / layer / subgrade MN/m, severity index, W_z.

    The severity index is the position in :data:`~trc_monitor.base.severity.SEVERITIES`.
    """

    v: NDArray[np.float64]
    krp: NDArray[np.float64]
    krl: NDArray[np.float64]
    ksg: NDArray[np.float64]
    sev: NDArray[np.int64]
    wz: NDArray[np.float64]

    def take(self, idx: NDArray[np.int64]) -> Data:
        """The rows ``idx`` of every column."""
        return Data(v=self.v[idx], krp=self.krp[idx], krl=self.krl[idx], ksg=self.ksg[idx],
                    sev=self.sev[idx], wz=self.wz[idx])


def paper_form(p: NDArray[np.float64], d: Data) -> NDArray[np.float64]:
    """W of the ``'paper'`` form (eq. 16 with free coefficients) at every row of ``d``.

    Parameters
    ----------
    p : ndarray
        The coefficients in the order of :data:`PAPER_NAMES`.
    d : Data
        The query rows (``d.wz`` is not used).

    Returns
    -------
    ndarray
        W per row.
    """
    s = np.array([p[0], p[1], 1.0])[d.sev]
    inner = np.maximum(p[6] + p[7] * np.sqrt(d.krl), 0.0)
    return s * (np.exp(p[2] + p[3] * np.log(d.v)) + (p[4] + p[5] * np.sqrt(d.krp)) ** 2
                + np.sqrt(inner))


def loglinear_design(d: Data) -> NDArray[np.float64]:
    """The design matrix of the ``'loglinear'`` form: one column per name of LOGLIN_NAMES.

    Parameters
    ----------
    d : Data
        The rows.

    Returns
    -------
    ndarray
        Shape (rows, 6): severity indicators, ln V, ln K_RP, ln K_RL.
    """
    x = np.zeros((d.v.size, 6))
    x[np.arange(d.v.size), d.sev] = 1.0
    x[:, 3], x[:, 4], x[:, 5] = np.log(d.v), np.log(d.krp), np.log(d.krl)
    return x


def predict_form(form: str, p: NDArray[np.float64], d: Data) -> NDArray[np.float64]:
    """W of a refit form at every row of ``d``.

    Parameters
    ----------
    form : str
        ``'paper'`` or ``'loglinear'`` (see :data:`FORMS`).
    p : ndarray
        The coefficients, in the order of :data:`PAPER_NAMES` or :data:`LOGLIN_NAMES`.
    d : Data
        The query rows.

    Returns
    -------
    ndarray
        W per row.
    """
    if form == 'paper':
        return paper_form(p, d)
    return np.asarray(np.exp(loglinear_design(d) @ p))


@dataclass(frozen=True, kw_only=True)
class RefitModel:
    """A refit read from ``refit.json``: the chosen form, its coefficients and validity range.

    Parameters
    ----------
    form : str
        The chosen form, one of :data:`FORMS`.
    params : tuple of float
        Its coefficients (order of :data:`PAPER_NAMES` or :data:`LOGLIN_NAMES`).
    ranges : dict
        ``(low, high)`` of ``speed_kmh``, ``rail_pad_mn_per_m`` and
        ``resilient_layer_mn_per_m`` in the study.
    version : str
        ``refit/<study>/<form> (<interaction model>)``.
    """

    form: str
    params: tuple[float, ...]
    ranges: dict[str, tuple[float, float]]
    version: str

    def predict(self, inputs: PredictionInputs) -> Prediction:
        """The refit's W_z = TC_refit x VC (eq. 17-21) for the paper model's query.

        Parameters
        ----------
        inputs : PredictionInputs
            The query.

        Returns
        -------
        Prediction
            With the refit's ranges as extrapolation reasons and its version.
        """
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
    """Read ``refit.json`` as written by ``trc study``.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    RefitModel

    Raises
    ------
    CatalogError
        When the file cannot be read or is not a complete refit model; the message names it.
    """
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
