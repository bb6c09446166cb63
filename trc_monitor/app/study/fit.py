"""Refitting the prediction model to a study: the paper's forms with free coefficients, and
another family, compared by cross-validated error.

**Track coefficient (eq. 16).** ``W = s_sev [exp(b0 + b1 ln V) + (b2 + b3 sqrt K_RP)^2 +
sqrt(b4 + b5 sqrt K_RL)]`` with V in km/h and K in MN/m. One scale per severity multiplies
the bracket, and the bracket's own scale is free, so ``s_high = 1``. The published model in
the same normalisation is ``s = alpha_sev / alpha_high`` (1, 0.68, 0.42), ``b0 = -0.03 - 1``
(the exp(-1) of docs/prediction-model.md), ``(b2, b3) = e^-1/2 (1.4, 0.01)`` and
``(b4, b5) = e^-2 (5, 0.035)``. The fit is nonlinear least squares (scipy), started from the
published values.

**Other family: log-linear.** ``ln W = c_sev + c1 ln V + c2 ln K_RP + c3 ln K_RL``, fitted by
linear least squares on ln W. Like eq. 16 it has no subgrade term: the paper found the subgrade
insignificant, and a prediction query does not carry it.

**Vehicle (eq. 17-18).** ``F(phi) = 100 (W(phi) / W(0) - 1)`` against ``phi = 100 (DR /
DR_ref - 1)``. It is a polynomial of degree 6 (as printed, highest power first) fitted by
least squares.

The forms are evaluated by :mod:`trc_monitor.prediction.refit` (also the prediction source
that reads ``refit.json``); this module fits them.

**Choosing a form.** Forms are compared by k-fold cross-validated RMSE (seeded folds), never
by in-sample R^2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from trc_monitor.app.study.table import Cell
from trc_monitor.base.errors import InputError
from trc_monitor.base.severity import SEVERITIES
from trc_monitor.prediction.refit import (
    FORMS,
    LOGLIN_NAMES,
    PAPER_NAMES,
    Data,
    loglinear_design,
    paper_form,
    predict_form,
)
from trc_monitor.prediction.severity import ALPHA


def published_paper_params() -> dict[str, float]:
    """Eq. 16 of the paper (with its exp(-1)) in this module's normalisation."""
    e = math.exp(-1.0)
    return {'s_low': ALPHA['low'] / ALPHA['high'], 's_medium': ALPHA['medium'] / ALPHA['high'],
            'b0': -0.03 + math.log(ALPHA['high'] * e), 'b1': 0.2,
            'b2': 1.4 * math.sqrt(ALPHA['high'] * e), 'b3': 0.01 * math.sqrt(ALPHA['high'] * e),
            'b4': 5.0 * (ALPHA['high'] * e) ** 2, 'b5': 0.035 * (ALPHA['high'] * e) ** 2}


def track_data(cells: list[Cell]) -> Data:
    """The cells of a track study (no damping variation)."""
    cs = [c for c in cells if c.dr_primary is None and c.dr_secondary is None]
    if len(cs) < 10:
        raise InputError(f'{len(cs)} track cells: a refit needs at least 10')
    return Data(v=np.array([c.speed_kmh for c in cs]),
                krp=np.array([c.rail_pad_n_per_m / 1e6 for c in cs]),
                krl=np.array([c.resilient_layer_n_per_m2 / 1e6 for c in cs]),
                ksg=np.array([c.subgrade_n_per_m2 / 1e6 for c in cs]),
                sev=np.array([SEVERITIES.index(c.severity) for c in cs]),
                wz=np.array([c.wz_mean for c in cs]))


def fit_form(form: str, d: Data) -> NDArray[np.float64]:
    """Fit one form to the cells ``d``.

    ``'paper'`` is fitted by nonlinear least squares started from the published values,
    ``'loglinear'`` by linear least squares on ln W.

    Returns
    -------
    ndarray
        The coefficients, in the order of PAPER_NAMES or LOGLIN_NAMES.
    """
    if form == 'paper':
        p0 = np.array([published_paper_params()[k] for k in PAPER_NAMES])
        sol = least_squares(lambda p: paper_form(p, d) - d.wz, p0, x_scale='jac',
                            max_nfev=5000)
        return np.asarray(sol.x)
    if form == 'loglinear':
        coef, *_ = np.linalg.lstsq(loglinear_design(d), np.log(d.wz), rcond=None)
        return np.asarray(coef)
    raise InputError(f'{form=} must be one of {FORMS}')


def cv_rmse(form: str, d: Data, *, folds: int = 5, seed: int = 0) -> float:
    """k-fold cross-validated RMSE of W_z (folds drawn with a seeded permutation)."""
    order = np.random.default_rng(seed).permutation(d.wz.size)
    err = np.empty(d.wz.size)
    for k in range(folds):
        test = order[k::folds]
        train = np.setdiff1d(order, test)
        p = fit_form(form, d.take(train))
        err[test] = predict_form(form, p, d.take(test)) - d.wz[test]
    return float(np.sqrt(np.mean(err ** 2)))


@dataclass(frozen=True, kw_only=True)
class FormFit:
    """One fitted form: coefficients by name, in-sample R^2 and RMSE, CV RMSE, cells."""

    form: str
    params: dict[str, float]
    r2: float
    rmse: float
    cv_rmse: float
    n: int


@dataclass(frozen=True, kw_only=True)
class Refit:
    """Both fitted forms, the chosen one (lowest CV RMSE) and the ranges of the data."""

    fits: dict[str, FormFit]
    chosen: str
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)


def refit_track(cells: list[Cell], *, folds: int = 5) -> Refit:
    """Both forms on a track study, with in-sample and cross-validated error."""
    d = track_data(cells)
    fits = {}
    for form in FORMS:
        p = fit_form(form, d)
        pred = predict_form(form, p, d)
        ss_res = float(np.sum((d.wz - pred) ** 2))
        ss_tot = float(np.sum((d.wz - d.wz.mean()) ** 2))
        names = PAPER_NAMES if form == 'paper' else LOGLIN_NAMES
        fits[form] = FormFit(form=form, params=dict(zip(names, map(float, p))),
                             r2=1 - ss_res / ss_tot if ss_tot > 0 else 1.0,
                             rmse=math.sqrt(ss_res / d.wz.size),
                             cv_rmse=cv_rmse(form, d, folds=folds), n=int(d.wz.size))
    chosen = min(fits, key=lambda f: fits[f].cv_rmse)
    ranges = {'speed_kmh': (float(d.v.min()), float(d.v.max())),
              'rail_pad_mn_per_m': (float(d.krp.min()), float(d.krp.max())),
              'resilient_layer_mn_per_m': (float(d.krl.min()), float(d.krl.max()))}
    return Refit(fits=fits, chosen=chosen, ranges=ranges)


def fit_vehicle_polynomial(phi_pct: NDArray[np.float64], f_pct: NDArray[np.float64], *,
                           degree: int = 6) -> NDArray[np.float64]:
    """Least-squares polynomial F(phi), highest power first (the layout of eq. 17-18)."""
    phi, f = np.asarray(phi_pct, float), np.asarray(f_pct, float)
    if phi.size <= degree:
        raise InputError(f'{phi.size} points cannot fit a degree-{degree} polynomial')
    return np.asarray(np.polyfit(phi, f, degree))
