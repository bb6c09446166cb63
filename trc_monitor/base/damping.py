"""Damping ratios of the paper's eq. 12-13 and every conversion to and from them.

``DR = C / sqrt(K m)`` (Sadeghi et al., eq. 12 for the primary suspension with C_P, K_P and one
bogie frame m_b; eq. 13 for the secondary with C_S, K_S and the carbody m_C). The TC x VC model
measures a vehicle's damping as the percentage change ``phi`` from the reference ratios of the
CHR3 vehicle (paper §4.2, eq. 19-20, after Lei and Wang 2014), with the sign of the Figure 18
axes: ``phi = (DR / DR_ref - 1) x 100``.
"""
from __future__ import annotations

import math

from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import positive

#: The CHR3 reference damping ratios of eq. 19-20 (paper §4.2, after Lei and Wang 2014).
DR_PRIMARY_REF = 1.23
DR_SECONDARY_REF = 0.67


def damping_ratio(*, damping_n_s_per_m: float, stiffness_n_per_m: float, mass_kg: float) -> float:
    """The damping ratio of one suspension stage, DR = C / sqrt(K m) (paper eq. 12-13).

    Parameters
    ----------
    damping_n_s_per_m : float
        Viscous damping C of the stage, >= 0 [N s/m].
    stiffness_n_per_m : float
        Stiffness K of the stage, > 0 [N/m].
    mass_kg : float
        The mass it carries, > 0 [kg]: one bogie frame (primary) or the carbody (secondary).

    Returns
    -------
    float
        DR [1].
    """
    c = float(damping_n_s_per_m)
    if not math.isfinite(c) or c < 0.0:
        raise InputError(f'{damping_n_s_per_m=!r} must be >= 0')
    return c / math.sqrt(positive('stiffness_n_per_m', stiffness_n_per_m)
                         * positive('mass_kg', mass_kg))


def damping_from_ratio(*, damping_ratio: float, stiffness_n_per_m: float,
                       mass_kg: float) -> float:
    """The viscous damping of a stage with a given damping ratio, C = DR sqrt(K m) (eq. 12-13).

    Parameters
    ----------
    damping_ratio : float
        DR, >= 0 [1].
    stiffness_n_per_m : float
        Stiffness K of the stage, > 0 [N/m].
    mass_kg : float
        The mass it carries, > 0 [kg].

    Returns
    -------
    float
        C [N s/m].
    """
    dr = float(damping_ratio)
    if not math.isfinite(dr) or dr < 0.0:
        raise InputError(f'{damping_ratio=!r} must be >= 0')
    return dr * math.sqrt(positive('stiffness_n_per_m', stiffness_n_per_m)
                          * positive('mass_kg', mass_kg))


def phi_pct(dr: float, dr_ref: float) -> float:
    """Percentage change of a damping ratio from the reference, (DR / DR_ref - 1) x 100.

    Parameters
    ----------
    dr : float
        The damping ratio [1].
    dr_ref : float
        The reference ratio [1], e.g. :data:`DR_PRIMARY_REF` or :data:`DR_SECONDARY_REF`.

    Returns
    -------
    float
        phi [%] on the axes of the paper's Figure 18.
    """
    return (dr / dr_ref - 1.0) * 100.0
