"""Unit conversions used across the package (one definition each): 1 km/h = 1000 m / 3600 s."""
from __future__ import annotations


def kmh_to_mps(speed_kmh: float) -> float:
    """Convert a speed from km/h to m/s.

    Parameters
    ----------
    speed_kmh : float
        Speed in km/h.

    Returns
    -------
    float
        Speed in m/s, ``speed_kmh / 3.6``.
    """
    return speed_kmh / 3.6


def mps_to_kmh(speed_mps: float) -> float:
    """Convert a speed from m/s to km/h.

    Parameters
    ----------
    speed_mps : float
        Speed in m/s.

    Returns
    -------
    float
        Speed in km/h, ``speed_mps * 3.6``.
    """
    return speed_mps * 3.6
