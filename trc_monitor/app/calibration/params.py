"""The model parameters a calibration may free: catalog fields of a vehicle or a track system.

Each free parameter is named by its field in ``config/vehicles.yaml`` or ``config/tracks.yaml``
(``secondary.damping_n_s_per_m``, ``carbody_pitch_inertia_kg_m2``, ``rail_pad_stiffness_n_per_m``
...) and given bounds ``lo:hi`` in the catalog's unit. A vehicle value the catalog leaves null is
taken from the estimates of ``config/simulation.yaml``, as the model does (its *default*); the
bounds must contain that default, so a fit can always answer "the default was right".
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from trc_monitor.base.errors import InputError
from trc_monitor.catalog.tracks import TrackSystem
from trc_monitor.catalog.vehicles import Vehicle
from trc_monitor.simulation.model import SimConfig, side_vehicle

#: Vehicle fields, catalog name -> the estimate key of simulation.yaml (None: always in the
#: catalog).
VEHICLE_FIELDS = {
    'carbody_mass_kg': None,
    'carbody_pitch_inertia_kg_m2': 'carbody_pitch_inertia_kg_m2',
    'bogie_mass_kg': None,
    'bogie_pitch_inertia_kg_m2': 'bogie_pitch_inertia_kg_m2',
    'primary.stiffness_n_per_m': None,
    'primary.damping_n_s_per_m': 'primary_damping_n_s_per_m',
    'secondary.stiffness_n_per_m': None,
    'secondary.damping_n_s_per_m': 'secondary_damping_n_s_per_m',
}
#: Track fields (the ones the full model reads from the top level of a track entry).
TRACK_FIELDS = ('rail_pad_stiffness_n_per_m', 'resilient_layer_stiffness_n_per_m2',
                'subgrade_stiffness_n_per_m2')
KNOWN = tuple(VEHICLE_FIELDS) + TRACK_FIELDS
#: The most parameters one calibration may free (a quadratic surface in p parameters needs
#: (p+1)(p+2)/2 coefficients; docs/benchmarks.md gives the cost).
MAX_FREE = 6


@dataclass(frozen=True, kw_only=True)
class FreeParameter:
    """One freed catalog field, its bounds and the value the uncalibrated model uses."""

    name: str
    kind: str              # 'vehicle' or 'track'
    lo: float
    hi: float
    default: float

    def to_unit(self, value: float) -> float:
        """``value`` on the fit's scale: log, with the bounds at -1 and +1."""
        return 2.0 * math.log(value / self.lo) / math.log(self.hi / self.lo) - 1.0

    def from_unit(self, u: float) -> float:
        """The catalog value at ``u`` on the fit's scale (:meth:`to_unit` inverted)."""
        return self.lo * math.exp((u + 1.0) / 2.0 * math.log(self.hi / self.lo))


def full_vehicle(v: Vehicle, conf: SimConfig) -> Vehicle:
    """``v`` with every value the model needs filled in: a null catalog value takes its
    estimate from ``conf`` (what :func:`~trc_monitor.simulation.model.side_vehicle` does), so
    the result simulates identically and needs no estimates."""
    sv = side_vehicle(v, conf)               # raises when a value is neither given nor estimated
    return replace(
        v, carbody_pitch_inertia_kg_m2=2 * sv.carbody_pitch_inertia_kg_m2,
        bogie_pitch_inertia_kg_m2=2 * sv.bogie_pitch_inertia_kg_m2,
        wheelset_mass_kg=2 * sv.wheel_mass_kg,
        primary=replace(v.primary, damping_n_s_per_m=sv.primary_damping_n_s_per_m),
        secondary=replace(v.secondary, damping_n_s_per_m=sv.secondary_damping_n_s_per_m),
        bogie_half_spacing_m=sv.bogie_half_spacing_m, wheelbase_half_m=sv.wheelbase_half_m)


def vehicle_value(v: Vehicle, name: str) -> float:
    """The value of the vehicle field ``name`` (e.g. ``secondary.damping_n_s_per_m``)."""
    head, _, tail = name.partition('.')
    out = getattr(getattr(v, head), tail) if tail else getattr(v, head)
    if out is None:
        raise InputError(f'vehicle {v.name!r}: {name} has no value')
    return float(out)


def with_vehicle_value(v: Vehicle, name: str, value: float) -> Vehicle:
    """``v`` with the field ``name`` set to ``value``."""
    head, _, tail = name.partition('.')
    if tail:
        kw: dict[str, Any] = {head: replace(getattr(v, head), **{tail: value})}
        return replace(v, **kw)
    kw = {head: value}
    return replace(v, **kw)


def with_track_value(t: TrackSystem, name: str, value: float) -> TrackSystem:
    """``t`` with the field ``name`` set to ``value`` (and its copy in ``structure``)."""
    kw: dict[str, Any] = {name: value}
    out = replace(t, **kw)
    s = out.structure
    if s is not None and name == 'resilient_layer_stiffness_n_per_m2':
        out = replace(out, structure=replace(s, resilient_layer=replace(
            s.resilient_layer, stiffness_n_per_m2=value)))
    elif s is not None and name == 'subgrade_stiffness_n_per_m2':
        out = replace(out, structure=replace(s, subgrade=replace(
            s.subgrade, stiffness_n_per_m2=value)))
    return out


def track_value(t: TrackSystem, name: str) -> float:
    """The value of the track field ``name``; the full model's copy for the subgrade."""
    if name == 'subgrade_stiffness_n_per_m2' and t.structure is not None:
        return t.structure.subgrade.stiffness_n_per_m2
    out = getattr(t, name)
    if out is None:
        raise InputError(f'track {t.name!r}: {name} has no value')
    return float(out)


def parse_free(text: str) -> tuple[str, float, float]:
    """``NAME=LO:HI`` -> (name, lo, hi); the error names the bad part."""
    name, eq, bounds = text.partition('=')
    lo_s, colon, hi_s = bounds.partition(':')
    if not eq or not colon:
        raise InputError(f'--free {text!r} must be NAME=LO:HI, e.g. '
                         'secondary.damping_n_s_per_m=5e3:5e4')
    try:
        lo, hi = float(lo_s), float(hi_s)
    except ValueError as err:
        raise InputError(f'--free {text!r}: bounds {bounds!r} are not two numbers') from err
    return name.strip(), lo, hi


def free_parameters(specs: list[tuple[str, float, float]], *, vehicle: Vehicle,
                    track: TrackSystem | None, conf: SimConfig) -> tuple[FreeParameter, ...]:
    """Validate the freed parameters against the model, before any simulation.

    Parameters
    ----------
    specs : list of (name, lo, hi)
        Catalog field names with their bounds (catalog units).
    vehicle : Vehicle
        The vehicle being calibrated (its null values take their estimates from ``conf``).
    track : TrackSystem or None
        The one track system of the fitted segments, or None when they have several (then no
        track field may be freed).
    conf : SimConfig
        The simulation settings and estimates.

    Returns
    -------
    tuple of FreeParameter
        In the order given.

    Raises
    ------
    InputError
        A name the model does not have, a parameter given twice, bounds that are not
        0 < lo < hi or that exclude the default, too many parameters.
    """
    if not specs:
        raise InputError('give at least one --free NAME=LO:HI; known names: ' + ', '.join(KNOWN))
    if len(specs) > MAX_FREE:
        raise InputError(f'{len(specs)} free parameters: at most {MAX_FREE}')
    full = full_vehicle(vehicle, conf)
    out: list[FreeParameter] = []
    for name, lo, hi in specs:
        if name not in KNOWN:
            raise InputError(f'--free {name!r} is not a parameter of the model; known: '
                             + ', '.join(KNOWN))
        if any(p.name == name for p in out):
            raise InputError(f'--free {name!r} is given twice')
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise InputError(f'--free {name}: bounds {lo:g}:{hi:g} must be 0 < lo < hi')
        if name in VEHICLE_FIELDS:
            kind, default = 'vehicle', vehicle_value(full, name)
        else:
            if track is None:
                raise InputError(f'--free {name}: the fitted segments have more than one track '
                                 'system; fit segments of one track to free a track field')
            kind, default = 'track', track_value(track, name)
        if not lo <= default <= hi:
            raise InputError(f'--free {name}: bounds {lo:g}:{hi:g} exclude the default '
                             f'{default:g} (the uncalibrated model); widen them')
        out.append(FreeParameter(name=name, kind=kind, lo=lo, hi=hi, default=default))
    return tuple(out)


def apply(params: tuple[FreeParameter, ...], values: tuple[float, ...], *, vehicle: Vehicle,
          track: TrackSystem | None) -> tuple[Vehicle, TrackSystem | None]:
    """The vehicle and track with the free parameters set to ``values`` (catalog units)."""
    v, t = vehicle, track
    for p, x in zip(params, values):
        if p.kind == 'vehicle':
            v = with_vehicle_value(v, p.name, x)
        else:
            assert t is not None
            t = with_track_value(t, p.name, x)
    return v, t
