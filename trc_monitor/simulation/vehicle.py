"""The 10-DOF vehicle of paper §2 (eq. 2-5), derived from its free-body diagram.

The printed eq. 3-4 are damaged (rows repeated, terms missing), so the matrices are built from
the potential energy instead: every spring adds k e e^T, every damper c e e^T, where e maps the
DOFs to that element's deflection. That makes them symmetric by construction, with four
zero-energy modes (the free vehicle's bounce and pitch, and each bogie pitching with its wheels
following, which stretches no spring since the secondary acts at the bogie centre). Both are
tested, with the natural frequencies against hand formulas.

DOFs (eq. 5): [z_c, th_c, z_b1, th_b1, z_b2, th_b2, z_w1, z_w2, z_w3, z_w4], z **downwards** (so
the wheel-rail compression of eq. 6 is z_w - z_rail - r), th such that a point at longitudinal
position a on a body moves z + a th. Bogie 1 leads at a = +L_c; wheel 1 leads its bogie at
+L_b. The model runs on one rail, so every mass, inertia, stiffness and damping is the share of
one side of the vehicle (half of the vehicle's values); the natural frequencies are those of the
whole vehicle.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.validate import positive

G_MPS2 = 9.80665
N_DOF = 10


@dataclass(frozen=True, kw_only=True)
class SideVehicle:
    """One side of a vehicle, as the 2D model on one rail carries it."""

    carbody_mass_kg: float
    carbody_pitch_inertia_kg_m2: float
    bogie_mass_kg: float
    bogie_pitch_inertia_kg_m2: float
    wheel_mass_kg: float                  # half a wheelset
    primary_stiffness_n_per_m: float      # one axle box
    primary_damping_n_s_per_m: float
    secondary_stiffness_n_per_m: float    # one bogie side
    secondary_damping_n_s_per_m: float
    bogie_half_spacing_m: float           # L_c
    wheelbase_half_m: float               # L_b

    def __post_init__(self) -> None:
        for name in ('carbody_mass_kg', 'carbody_pitch_inertia_kg_m2', 'bogie_mass_kg',
                     'bogie_pitch_inertia_kg_m2', 'wheel_mass_kg', 'primary_stiffness_n_per_m',
                     'secondary_stiffness_n_per_m', 'bogie_half_spacing_m', 'wheelbase_half_m'):
            positive(name, getattr(self, name))
        for name in ('primary_damping_n_s_per_m', 'secondary_damping_n_s_per_m'):
            if not getattr(self, name) >= 0:
                raise ValueError(f'{name}={getattr(self, name)!r} must be >= 0')

    @property
    def wheel_offsets_m(self) -> NDArray[np.float64]:
        """Longitudinal positions of wheels 1-4 from the carbody centre (leading first)."""
        lc, lb = self.bogie_half_spacing_m, self.wheelbase_half_m
        return np.array([lc + lb, lc - lb, -lc + lb, -lc - lb])


def _elements(v: SideVehicle) -> list[tuple[NDArray[np.float64], float, float]]:
    """(e, k, c) of every suspension element: deflection = e . dofs."""
    out = []
    for i, a in enumerate((v.bogie_half_spacing_m, -v.bogie_half_spacing_m)):
        e = np.zeros(N_DOF)
        e[2 + 2 * i], e[0], e[1] = 1.0, -1.0, -a          # z_b - (z_c + a th_c)
        out.append((e, v.secondary_stiffness_n_per_m, v.secondary_damping_n_s_per_m))
    for w in range(4):
        bogie = w // 2
        b = v.wheelbase_half_m if w % 2 == 0 else -v.wheelbase_half_m
        e = np.zeros(N_DOF)
        e[6 + w], e[2 + 2 * bogie], e[3 + 2 * bogie] = 1.0, -1.0, -b   # z_w - (z_b + b th_b)
        out.append((e, v.primary_stiffness_n_per_m, v.primary_damping_n_s_per_m))
    return out


def vehicle_matrices(v: SideVehicle) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                              NDArray[np.float64]]:
    """(M, C, K) of eq. 2-4, 10 x 10."""
    m = np.diag([v.carbody_mass_kg, v.carbody_pitch_inertia_kg_m2, v.bogie_mass_kg,
                 v.bogie_pitch_inertia_kg_m2, v.bogie_mass_kg, v.bogie_pitch_inertia_kg_m2,
                 v.wheel_mass_kg, v.wheel_mass_kg, v.wheel_mass_kg, v.wheel_mass_kg])
    k = np.zeros((N_DOF, N_DOF))
    c = np.zeros((N_DOF, N_DOF))
    for e, ke, ce in _elements(v):
        k += ke * np.outer(e, e)
        c += ce * np.outer(e, e)
    return m, c, k


def gravity_forces(v: SideVehicle) -> NDArray[np.float64]:
    """Weights on each DOF (z down, so +m g)."""
    m, _, _ = vehicle_matrices(v)
    f = np.diag(m).copy() * G_MPS2
    f[[1, 3, 5]] = 0.0
    return f


def static_wheel_loads_n(v: SideVehicle) -> NDArray[np.float64]:
    """Wheel loads at rest: each wheel carries a quarter of the carbody, half a bogie and itself
    (the layout is symmetric about the carbody centre and about each bogie centre)."""
    w = (v.carbody_mass_kg / 4 + v.bogie_mass_kg / 2 + v.wheel_mass_kg) * G_MPS2
    return np.full(4, w)
