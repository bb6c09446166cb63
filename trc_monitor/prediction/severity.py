"""What a severity class means to the prediction model: alpha_Irr of the paper's eq. 16.

The classes themselves (names, amplitude limits, FRA classes) are in
:mod:`trc_monitor.base.severity`.
"""
from __future__ import annotations

from trc_monitor.base.severity import Severity

#: alpha_Irr of eq. 16, per severity.
ALPHA = {'low': 0.42, 'medium': 0.68, 'high': 1.0}


def severity_alpha(severity: Severity) -> float:
    """alpha_Irr of eq. 16 for a severity class.

    Parameters
    ----------
    severity : Severity
        The class of the track's irregularity.

    Returns
    -------
    float
        0.42 (low), 0.68 (medium) or 1.0 (high).
    """
    return ALPHA[severity.name]
