"""The vehicle catalog (``config/vehicles.yaml``): physical parameter sets of the 2D model.

Conventions, those of the paper's 10-DOF model (§2, eq. 2-4): one carbody, two bogies, four
wheelsets; masses and inertias are those of the whole vehicle. ``primary`` and ``secondary`` are
one suspension element of one side: one axle box spring (wheelset to bogie frame) and one
secondary spring (bogie to carbody), which is what a 2D model on one rail carries (docs/catalogs.md
gives the evidence: with these readings Table 2 gives a 1.1 Hz carbody and a 3.6 Hz bogie). The
damping ratios of eq. 12-13 are
DR_P = C_P / sqrt(K_P m_b) and DR_S = C_S / sqrt(K_S m_C), with m_b one bogie frame and m_C the
whole carbody. A value the paper does not give is ``null`` in the file and ``None`` here.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from trc_monitor.base.damping import damping_ratio
from trc_monitor.base.errors import CatalogError
from trc_monitor.base.resources import cached_by_content, config_path
from trc_monitor.catalog.fields import Fields, catalog_root


@dataclass(frozen=True, kw_only=True)
class Suspension:
    """One suspension stage: vertical stiffness and viscous damping of one element."""

    stiffness_n_per_m: float
    damping_n_s_per_m: float | None


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """A rail vehicle as the 10-DOF model sees it."""

    name: str
    description: str
    sources: tuple[str, ...]
    carbody_mass_kg: float
    carbody_pitch_inertia_kg_m2: float | None
    bogie_mass_kg: float
    bogie_pitch_inertia_kg_m2: float | None
    wheelset_mass_kg: float | None
    primary: Suspension
    secondary: Suspension
    bogie_half_spacing_m: float | None   # L_c: carbody centre to bogie pivot
    wheelbase_half_m: float | None       # L_b: bogie centre to axle
    axle_load_kg: float | None

    @property
    def damping_known(self) -> bool:
        """True when both the primary and the secondary damping are given."""
        return (self.primary.damping_n_s_per_m is not None
                and self.secondary.damping_n_s_per_m is not None)

    def damping_ratios(self) -> tuple[float, float] | None:
        """(DR_P, DR_S) of eq. 12-13, or None when a damping value is unknown."""
        cp, cs = self.primary.damping_n_s_per_m, self.secondary.damping_n_s_per_m
        if cp is None or cs is None:
            return None
        return (damping_ratio(damping_n_s_per_m=cp, stiffness_n_per_m=self.primary
                              .stiffness_n_per_m, mass_kg=self.bogie_mass_kg),
                damping_ratio(damping_n_s_per_m=cs, stiffness_n_per_m=self.secondary
                              .stiffness_n_per_m, mass_kg=self.carbody_mass_kg))


#: the vehicle of the paper model when nothing names one (it runs on :data:`DEFAULT_LINE`)
DEFAULT_VEHICLE = 'isfahan_metro'
_KEYS = ('description', 'sources', 'carbody_mass_kg', 'carbody_pitch_inertia_kg_m2',
         'bogie_mass_kg', 'bogie_pitch_inertia_kg_m2', 'wheelset_mass_kg', 'primary',
         'secondary', 'bogie_half_spacing_m', 'wheelbase_half_m', 'axle_load_kg')


def _suspension(data: object, path: Path, where: str) -> Suspension:
    f = Fields(data, path=path, where=where, allowed=('stiffness_n_per_m', 'damping_n_s_per_m'))
    return Suspension(stiffness_n_per_m=f.number('stiffness_n_per_m'),
                      damping_n_s_per_m=f.optional_number('damping_n_s_per_m', strict=False))


def load_vehicles(path: Path | None = None) -> dict[str, Vehicle]:
    """Read and validate the vehicle catalog; the shipped one by default.

    Validated once per process while the file's bytes stay the same
    (:func:`~trc_monitor.base.resources.cached_by_content`); every call gets its own dict of
    the (frozen) vehicles.
    """
    p = path if path is not None else config_path('vehicles.yaml')
    return dict(cached_by_content(('vehicles', str(p)), [p], lambda: (_read_vehicles(p), [p])))


def _read_vehicles(p: Path) -> dict[str, Vehicle]:
    out = {}
    for name, entry in catalog_root(p, 'vehicles')[0].items():
        where = f'vehicles.{name}'
        f = Fields(entry, path=p, where=where, allowed=_KEYS)
        out[name] = Vehicle(
            name=name, description=f.text('description'), sources=f.texts('sources'),
            carbody_mass_kg=f.number('carbody_mass_kg'),
            carbody_pitch_inertia_kg_m2=f.optional_number('carbody_pitch_inertia_kg_m2'),
            bogie_mass_kg=f.number('bogie_mass_kg'),
            bogie_pitch_inertia_kg_m2=f.optional_number('bogie_pitch_inertia_kg_m2'),
            wheelset_mass_kg=f.optional_number('wheelset_mass_kg'),
            primary=_suspension(f.raw('primary'), p, where + '.primary'),
            secondary=_suspension(f.raw('secondary'), p, where + '.secondary'),
            bogie_half_spacing_m=f.optional_number('bogie_half_spacing_m'),
            wheelbase_half_m=f.optional_number('wheelbase_half_m'),
            axle_load_kg=f.optional_number('axle_load_kg'))
    return out


def get_vehicle(name: str, path: Path | None = None) -> Vehicle:
    """One vehicle by name; the error lists the names there are."""
    vehicles = load_vehicles(path)
    if name not in vehicles:
        raise CatalogError(f'vehicle {name!r} is not in the catalog; known: '
                           + ', '.join(sorted(vehicles)))
    return vehicles[name]
