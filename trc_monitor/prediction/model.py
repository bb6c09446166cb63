"""The TRC prediction model of Sadeghi et al.: TRC = TC x VC (paper eq. 14, eq. 12-21).

Two readings of the printed text are decisions of this project; the evidence is in
``docs/prediction-model.md``.

* **Eq. 16 carries a factor exp(-1).** As printed, eq. 16 gives 2.66-2.71 x the paper's own
  Table 7 predictions for the Table 6 inputs, with a nearly constant ratio; the least-squares
  scale over the four cases is 0.370, within 0.7 % of 1/e = 0.368. With exp(-1) applied to the
  bracket the four cases come out 1.665, 1.716, 0.966 and 0.998 against 1.67, 1.72, 0.98 and 1.02.
* **phi = (DR / DR_ref - 1) x 100,** the axis definition of Figure 18 that the eq. 17-18
  polynomials were fitted to, not the opposite sign printed in eq. 19-20. With this sign a
  vehicle without secondary damping (phi_S = -100) is 39 % less comfortable, which is the
  paper's "up to 45 %"; with the printed sign removing all damping would change TRC by 1.4 %.

The fitted ranges (§4): 10-100 km/h, rail pads 15-500 MN/m, resilient layers 5-5000 MN/m, and
phi within +-100 % (damping ratios 0 to twice the CHR3 reference). A query outside them still
gets an answer, with every reason listed in :attr:`Prediction.extrapolation`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from trc_monitor.base.damping import DR_PRIMARY_REF, DR_SECONDARY_REF, phi_pct
from trc_monitor.base.errors import InputError
from trc_monitor.base.severity import Severity
from trc_monitor.base.validate import positive
from trc_monitor.prediction.severity import severity_alpha

MODEL_VERSION = 'sadeghi-tc-vc/1 (eq. 16 x exp(-1); phi per Figure 18 axes)'
#: eq. 17 and eq. 18 coefficients, highest power first, in percent of TRC per percent of DR.
FP_COEFFS = (3e-11, 1e-10, -1e-7, -3e-6, 1e-4, 0.0484, -0.0633)
FS_COEFFS = (-9e-13, 2e-10, 2e-8, -1e-5, 0.0019, -0.1074, 0.073)
#: The normalisation missing from the printed eq. 16 (see the module docstring).
TC_SCALE = math.exp(-1.0)

#: Fitted ranges of the parametric study (paper §4.1, Table 3; §4.2, Figure 18).
SPEED_RANGE_KMH = (10.0, 100.0)
RAIL_PAD_RANGE_MN_PER_M = (15.0, 500.0)
RESILIENT_RANGE_MN_PER_M = (5.0, 5000.0)
PHI_RANGE_PCT = (-100.0, 100.0)


def _polyval(coeffs: tuple[float, ...], x: float) -> float:
    out = 0.0
    for c in coeffs:
        out = out * x + c
    return out


def _polyder(coeffs: tuple[float, ...]) -> tuple[float, ...]:
    n = len(coeffs) - 1
    return tuple(c * (n - i) for i, c in enumerate(coeffs[:-1]))


def track_coefficient(*, rail_pad_mn_per_m: float, resilient_layer_mn_per_m: float,
                      speed_kmh: float, alpha: float) -> float:
    """TC of eq. 16, with the exp(-1) normalisation.

    ``TC = alpha e^-1 [exp(-0.03 + 0.2 ln V) + (1.4 + 0.01 sqrt K_RP)^2
    + sqrt(5 + 0.035 sqrt K_RL)]`` with V in km/h and K_RP, K_RL in MN/m.
    """
    v = positive('speed_kmh', speed_kmh)
    krp = positive('rail_pad_mn_per_m', rail_pad_mn_per_m)
    krl = positive('resilient_layer_mn_per_m', resilient_layer_mn_per_m)
    a = positive('alpha', alpha)
    bracket = (math.exp(-0.03 + 0.2 * math.log(v)) + (1.4 + 0.01 * math.sqrt(krp)) ** 2
               + math.sqrt(5.0 + 0.035 * math.sqrt(krl)))
    return a * TC_SCALE * bracket


def suspension_factors(*, dr_primary: float, dr_secondary: float) -> tuple[float, float]:
    """F_p and F_s of eq. 17-18 (fractions, not percent), phi per Figure 18's axes."""
    fp = _polyval(FP_COEFFS, phi_pct(dr_primary, DR_PRIMARY_REF)) / 100.0
    fs = _polyval(FS_COEFFS, phi_pct(dr_secondary, DR_SECONDARY_REF)) / 100.0
    return fp, fs


def vehicle_coefficient(*, dr_primary: float, dr_secondary: float) -> float:
    """VC = (1 + F_p)(1 + F_s), eq. 21. At the CHR3 reference it is 1.0001 (the fits' intercepts).
    """
    for name, v in (('dr_primary', dr_primary), ('dr_secondary', dr_secondary)):
        if not math.isfinite(v) or v < 0.0:
            raise InputError(f'{name}={v!r} must be a damping ratio >= 0')
    fp, fs = suspension_factors(dr_primary=dr_primary, dr_secondary=dr_secondary)
    return (1.0 + fp) * (1.0 + fs)


@dataclass(frozen=True, kw_only=True)
class PredictionInputs:
    """Everything eq. 14 takes, in the model's units."""

    rail_pad_mn_per_m: float
    resilient_layer_mn_per_m: float
    speed_kmh: float
    severity: Severity
    dr_primary: float | None = None     # None: damping unknown, VC = 1 (the CHR3 reference)
    dr_secondary: float | None = None

    def __post_init__(self) -> None:
        positive('rail_pad_mn_per_m', self.rail_pad_mn_per_m)
        positive('resilient_layer_mn_per_m', self.resilient_layer_mn_per_m)
        positive('speed_kmh', self.speed_kmh)
        if (self.dr_primary is None) != (self.dr_secondary is None):
            raise InputError('dr_primary and dr_secondary must be given together '
                             f'(got dr_primary={self.dr_primary!r}, '
                             f'dr_secondary={self.dr_secondary!r})')


@dataclass(frozen=True, kw_only=True)
class Prediction:
    """One predicted W_z and how it was reached."""

    wz: float
    tc: float
    vc: float
    vc_assumed: bool                 # True when the vehicle's damping is unknown and VC = 1
    extrapolation: tuple[str, ...]   # one reason per input outside the fitted range
    inputs: PredictionInputs
    model_version: str = MODEL_VERSION

    @property
    def extrapolated(self) -> bool:
        """True when some input lies outside the fitted range (see ``extrapolation``)."""
        return bool(self.extrapolation)


def _outside(name: str, value: float, lo: float, hi: float, unit: str) -> list[str]:
    if lo <= value <= hi:
        return []
    return [f'{name}={value:g} outside the fitted {lo:g}-{hi:g}{unit}']


def extrapolation_reasons(inputs: PredictionInputs) -> tuple[str, ...]:
    """Why a query lies outside the range the model was fitted on; empty when inside."""
    out = _outside('speed_kmh', inputs.speed_kmh, *SPEED_RANGE_KMH, ' km/h')
    out += _outside('rail_pad_mn_per_m', inputs.rail_pad_mn_per_m, *RAIL_PAD_RANGE_MN_PER_M,
                    ' MN/m')
    out += _outside('resilient_layer_mn_per_m', inputs.resilient_layer_mn_per_m,
                    *RESILIENT_RANGE_MN_PER_M, ' MN/m')
    if inputs.dr_primary is not None and inputs.dr_secondary is not None:
        out += _outside('phi_primary_pct', phi_pct(inputs.dr_primary, DR_PRIMARY_REF),
                        *PHI_RANGE_PCT, ' %')
        out += _outside('phi_secondary_pct', phi_pct(inputs.dr_secondary, DR_SECONDARY_REF),
                        *PHI_RANGE_PCT, ' %')
    if inputs.severity.beyond_fit:
        out.append(f'irregularity max_amplitude_mm={inputs.severity.max_amplitude_mm:g} above '
                   'the 9 mm of the high class')
    return tuple(out)


def predict(inputs: PredictionInputs) -> Prediction:
    """The predicted Sperling W_z of eq. 14, with its extrapolation flags."""
    tc = track_coefficient(rail_pad_mn_per_m=inputs.rail_pad_mn_per_m,
                           resilient_layer_mn_per_m=inputs.resilient_layer_mn_per_m,
                           speed_kmh=inputs.speed_kmh, alpha=severity_alpha(inputs.severity))
    if inputs.dr_primary is None or inputs.dr_secondary is None:
        vc, assumed = 1.0, True
    else:
        vc = vehicle_coefficient(dr_primary=inputs.dr_primary, dr_secondary=inputs.dr_secondary)
        assumed = False
    return Prediction(wz=tc * vc, tc=tc, vc=vc, vc_assumed=assumed,
                      extrapolation=extrapolation_reasons(inputs), inputs=inputs)


@dataclass(frozen=True, kw_only=True)
class Sensitivity:
    """dW_z/dparameter at one query, exact (differentiated eq. 16-18)."""

    parameter: str
    unit: str
    value: float
    derivative: float            # W_z per unit of the parameter
    elasticity: float            # % change of W_z per % change of the parameter


def sensitivities(inputs: PredictionInputs) -> tuple[Sensitivity, ...]:
    """Exact partial derivatives of W_z = TC x VC with respect to each continuous input.

    TC terms: d/dV [e^-0.03 V^0.2] = 0.2 e^-0.03 V^-0.8; d/dK [(1.4 + 0.01 sqrt K)^2]
    = 0.01 (1.4 + 0.01 sqrt K) / sqrt K; d/dK [sqrt(5 + 0.035 sqrt K)] = 0.035 / (4 sqrt K
    sqrt(5 + 0.035 sqrt K)). VC terms: dF/dDR = F'(phi) / DR_ref (phi and F in percent).
    """
    p = predict(inputs)
    k = severity_alpha(inputs.severity) * TC_SCALE * p.vc
    v, krp, krl = inputs.speed_kmh, inputs.rail_pad_mn_per_m, inputs.resilient_layer_mn_per_m
    rows = [
        ('speed_kmh', 'km/h', v, k * 0.2 * math.exp(-0.03) * v ** -0.8),
        ('rail_pad_mn_per_m', 'MN/m', krp, k * 0.01 * (1.4 + 0.01 * math.sqrt(krp))
         / math.sqrt(krp)),
        ('resilient_layer_mn_per_m', 'MN/m', krl,
         k * 0.035 / (4.0 * math.sqrt(krl) * math.sqrt(5.0 + 0.035 * math.sqrt(krl)))),
    ]
    if inputs.dr_primary is not None and inputs.dr_secondary is not None:
        fp, fs = suspension_factors(dr_primary=inputs.dr_primary,
                                    dr_secondary=inputs.dr_secondary)
        dfp = _polyval(_polyder(FP_COEFFS), phi_pct(inputs.dr_primary, DR_PRIMARY_REF)) \
            / DR_PRIMARY_REF
        dfs = _polyval(_polyder(FS_COEFFS), phi_pct(inputs.dr_secondary, DR_SECONDARY_REF)) \
            / DR_SECONDARY_REF
        rows.append(('dr_primary', '1', inputs.dr_primary, p.tc * dfp * (1.0 + fs)))
        rows.append(('dr_secondary', '1', inputs.dr_secondary, p.tc * (1.0 + fp) * dfs))
    return tuple(Sensitivity(parameter=n, unit=u, value=x, derivative=d,
                             elasticity=d * x / p.wz if p.wz else 0.0)
                 for n, u, x, d in rows)
