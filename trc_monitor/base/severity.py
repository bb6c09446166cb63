"""Irregularity severity: the class of a track's vertical profile, from a name or an amplitude.

The paper generates its random profiles from FRA classes 4, 5 and 6 and limits their amplitudes to
9, 5 and 2 mm for high, medium and low severity (§4.1); §6 classifies a measured field by its
largest amplitude (Isfahan 0.6 mm: low; Tehran 3 mm: medium). So a measured profile is classed by
``max |amplitude|``: <= 2 mm low, <= 5 mm medium, <= 9 mm high. Above 9 mm the class is still
``'high'`` but the model never saw such a track, so the result says so (``beyond_fit``).

What a class means to the prediction model (alpha_Irr of eq. 16) lives with the model, in
:mod:`trc_monitor.prediction.severity`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import choice

#: The name of a severity class.
SeverityName = Literal['low', 'medium', 'high']
SEVERITIES: tuple[SeverityName, ...] = ('low', 'medium', 'high')
#: Upper amplitude limit of each class in mm (§4.1: 2, 5 and 9 mm).
LIMIT_MM = {'low': 2.0, 'medium': 5.0, 'high': 9.0}
#: FRA class the paper generates for each severity (§4.1).
FRA_CLASS = {'low': 6, 'medium': 5, 'high': 4}


@dataclass(frozen=True, kw_only=True)
class Severity:
    """A severity class and where it came from.

    Parameters
    ----------
    name : str
        ``'low'``, ``'medium'`` or ``'high'``.
    max_amplitude_mm : float or None
        The largest measured amplitude the class was derived from; None when given as a class.
    beyond_fit : bool
        True when the amplitude is above the 9 mm of the high class (outside the paper's fit).
    """

    name: str
    max_amplitude_mm: float | None = None   # None when given as a class
    beyond_fit: bool = False                 # amplitude above the 9 mm the model was fitted on

    def __post_init__(self) -> None:
        choice('severity', self.name, SEVERITIES)


def severity_from_class(name: str) -> Severity:
    """The severity named ``'low'``, ``'medium'`` or ``'high'``.

    Parameters
    ----------
    name : str
        The class name; anything else raises :class:`~trc_monitor.base.errors.InputError`.

    Returns
    -------
    Severity
    """
    return Severity(name=choice('severity', name, SEVERITIES))


def severity_from_amplitude(max_amplitude_mm: float) -> Severity:
    """Class a profile by its largest absolute amplitude (§4.1 and §6 thresholds).

    Parameters
    ----------
    max_amplitude_mm : float
        ``max |amplitude|`` of the profile, finite and >= 0 [mm].

    Returns
    -------
    Severity
        The lowest class whose limit holds the amplitude; ``'high'`` with ``beyond_fit`` above
        9 mm.
    """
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
