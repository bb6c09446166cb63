"""Irregularity severity: the class of paper eq. 16, from a class name or a measured amplitude.

The paper generates its random profiles from FRA classes 4, 5 and 6 and limits their amplitudes to
9, 5 and 2 mm for high, medium and low severity (§4.1); §6 classifies a measured field by its
largest amplitude (Isfahan 0.6 mm: low; Tehran 3 mm: medium). So a measured profile is classed by
``max |amplitude|``: <= 2 mm low, <= 5 mm medium, <= 9 mm high. Above 9 mm the class is still
``'high'`` but the model never saw such a track, so the result says so (``beyond_fit``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from trc_monitor._validate import choice
from trc_monitor.errors import InputError

SEVERITIES = ('low', 'medium', 'high')
#: alpha_Irr of eq. 16, per severity.
ALPHA = {'low': 0.42, 'medium': 0.68, 'high': 1.0}
#: Upper amplitude limit of each class in mm (§4.1: 2, 5 and 9 mm).
LIMIT_MM = {'low': 2.0, 'medium': 5.0, 'high': 9.0}
#: FRA class the paper generates for each severity (§4.1).
FRA_CLASS = {'low': 6, 'medium': 5, 'high': 4}


@dataclass(frozen=True, kw_only=True)
class Severity:
    """A severity class and where it came from."""

    name: str
    max_amplitude_mm: float | None = None   # None when given as a class
    beyond_fit: bool = False                 # amplitude above the 9 mm the model was fitted on

    def __post_init__(self) -> None:
        choice('severity', self.name, SEVERITIES)

    @property
    def alpha(self) -> float:
        return ALPHA[self.name]


def severity_from_class(name: str) -> Severity:
    """The severity named ``'low'``, ``'medium'`` or ``'high'``."""
    return Severity(name=choice('severity', name, SEVERITIES))


def severity_from_amplitude(max_amplitude_mm: float) -> Severity:
    """Class a profile by its largest absolute amplitude in mm (§4.1 and §6 thresholds)."""
    try:
        a = float(max_amplitude_mm)
    except (TypeError, ValueError) as err:
        raise InputError(f'{max_amplitude_mm=!r} must be a number') from err
    if not math.isfinite(a) or a < 0.0:
        raise InputError(f'{max_amplitude_mm=!r} must be a finite amplitude >= 0 mm')
    for name in SEVERITIES:
        if a <= LIMIT_MM[name]:
            return Severity(name=name, max_amplitude_mm=a)
    return Severity(name='high', max_amplitude_mm=a, beyond_fit=True)
