"""Vehicle on slab track in the time domain: Newmark (average acceleration) with Hertz contact.

**Scheme.** Both subsystems are linear, so one step of the implicit Newmark scheme (beta 1/4,
gamma 1/2, unconditionally stable) makes each subsystem's new displacements affine in the four
contact forces F: ``u_track = u0 + Z F`` and ``u_vehicle = v0 - H F``. Hertz's law (eq. 6,
with loss of contact) then leaves four nonlinear equations ``F = C_H max(d0 - A F, 0)^1.5``,
solved by Newton's method. Each step costs one banded Cholesky solve of the track (factorised
once) and a 4 x 4 Newton iteration.

**The track** is one fixed FE stretch over the whole run plus ``margin_m`` beyond the wheels
and an absorbing zone of ``sponge_m`` at each end, factorised once. The unit-load responses of
the rail DOFs are computed when a wheel first reaches a node and dropped once every wheel has
passed it, so that part of the memory stays bounded. A window moving with the vehicle (same
matrices, shifted state) was tried and rejected for now: dropping and adding nodes at its ends
makes spurious contact-force oscillations, and unstable ones with absorbing ends
(docs/interaction-model.md).

**Start.** The run starts from the static equilibrium under gravity on a smooth track. The
irregularity is ramped in over the first ``ramp_m`` travelled (the same factor on every wheel,
so none starts with a step), and results are reported from ``settle_m`` on.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import positive
from trc_monitor.simulation.irregularity import Profile
from trc_monitor.simulation.track import (
    DOF_PER_NODE,
    HALF_BANDWIDTH,
    RAIL,
    SLAB,
    TrackModel,
    assemble,
    shape_functions,
    to_banded_upper,
)
from trc_monitor.simulation.vehicle import (
    SideVehicle,
    gravity_forces,
    static_wheel_loads_n,
    vehicle_matrices,
)

BETA, GAMMA = 0.25, 0.5
#: Newton's method on the four contact forces, both solvers: at most NEWTON_MAX_ITER iterations,
#: stopped when no force moves by more than NEWTON_RTOL x max(1 N, the largest force)
#: (docs/interaction-model.md explains the limit).
NEWTON_MAX_ITER = 30
NEWTON_RTOL = 1e-6
#: Recorded columns of a step: t, carbody, 2 bogies, 4 wheels, 4 contact forces, 4 rail
#: displacements under the wheels; probe columns (rail, slab per probe) follow.
REC_COLUMNS = 16
#: Steps handed to the recorder at once (bounds the solver's memory, not the histories').
RECORD_BLOCK = 4096


def hertz_constant(wheel_radius_m: float) -> float:
    """C_H of eq. 6 in N/m^1.5 from Zhai's formula for a worn tread, G = 4.57 R^-0.149 1e-8
    m/N^(2/3) with R in m, F = (delta / G)^1.5 (Zhai, Vehicle-track coupled dynamics, 2020)."""
    g = 4.57e-8 * positive('wheel_radius_m', wheel_radius_m) ** -0.149
    return g ** -1.5


@dataclass(frozen=True, kw_only=True)
class SimSettings:
    """Settings of one run: speed, time step, run-in, output grid, Hertz constant, track margins.

    The irregularity is ramped in over ``ramp_m`` and results start after ``settle_m``
    (``settle_m >= ramp_m >= 0``).
    """

    speed_mps: float
    dt_s: float = 1.0 / 2560.0
    ramp_m: float = 20.0
    settle_m: float = 30.0
    output_rate_hz: float = 640.0
    hertz_n_per_m15: float = hertz_constant(0.42)
    sponge_m: float = 12.0       # absorbing zone at each end of the track
    margin_m: float = 12.0       # track beyond the wheels at both ends, inside the sponges

    def __post_init__(self) -> None:
        for name in ('speed_mps', 'dt_s', 'output_rate_hz', 'hertz_n_per_m15'):
            positive(name, getattr(self, name))
        if self.ramp_m < 0 or self.settle_m < self.ramp_m:
            raise InputError(f'settle_m={self.settle_m!r} must be >= ramp_m={self.ramp_m!r} '
                             '>= 0')


@dataclass(frozen=True, kw_only=True)
class SimResult:
    """Histories on the output grid, from the end of the settling distance."""

    t_s: NDArray[np.float64]
    chainage_m: NDArray[np.float64]           # of the carbody centre, from the run start
    carbody_acc_mps2: NDArray[np.float64]     # floor centre, z down
    bogie_acc_mps2: NDArray[np.float64]       # (n, 2)
    wheel_acc_mps2: NDArray[np.float64]       # (n, 4)
    contact_force_n: NDArray[np.float64]      # (n, 4)
    rail_disp_m: NDArray[np.float64]          # (n, 4) rail under each wheel
    static_wheel_load_n: float
    steps: int
    contact_losses: int                       # steps where some wheel lost contact
    probes: tuple[ProbeHistory, ...] = ()     # rail and slab at chosen chainages


@dataclass(frozen=True, kw_only=True)
class ProbeHistory:
    """Rail and slab displacement (z down, m) at one track node, on the output grid.

    ``chainage_m`` is the run chainage of the node the probe was snapped to (nodes lie one
    element apart); ``t_s`` are the output times at which the solver represents that point of
    the track (the whole run for the reference solver; the pass of the vehicle for the ring).
    """

    requested_m: float
    chainage_m: float
    t_s: NDArray[np.float64]
    rail_m: NDArray[np.float64]
    slab_m: NDArray[np.float64]


class Newmark:
    """Newmark average-acceleration constants and update, shared by both solvers."""

    def __init__(self, dt: float) -> None:
        self.a0 = 1.0 / (BETA * dt * dt)
        self.a1 = GAMMA / (BETA * dt)
        self.a2 = 1.0 / (BETA * dt)
        self.a3 = 1.0 / (2 * BETA) - 1.0
        self.a4 = GAMMA / BETA - 1.0
        self.a5 = dt / 2.0 * (GAMMA / BETA - 2.0)
        self.dt = dt

    @property
    def coefficients(self) -> NDArray[np.float64]:
        """(a0 .. a5) as one array, for the compiled loop of the ring solver."""
        return np.array([self.a0, self.a1, self.a2, self.a3, self.a4, self.a5])

    def update(self, u_new: NDArray[np.float64], u: NDArray[np.float64],
               v: NDArray[np.float64], a: NDArray[np.float64]
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Velocities and accelerations after a step to ``u_new`` from ``(u, v, a)``.

        Returns
        -------
        tuple of ndarray
            ``(v_new, a_new)``.
        """
        a_new = self.a0 * (u_new - u) - self.a2 * v - self.a3 * a
        v_new = v + self.dt * ((1.0 - GAMMA) * a + GAMMA * a_new)
        return v_new, a_new


class OutputRecorder:
    """The output grid of a run and the :class:`SimResult` built on it, for both solvers.

    A solver hands over its step records in blocks (rows of :data:`REC_COLUMNS` columns and its
    probe columns, time first); each column is interpolated linearly onto the output grid,
    ``t = settle_m / speed + k / output_rate_hz``, which starts at the end of the settling run.

    Parameters
    ----------
    settings : SimSettings
        The run's settings (speed, step, settling distance, output rate).
    steps : int
        The number of steps the run will take.
    first_row : ndarray
        The record at t = 0 (the static state), so a grid point before the first step is
        interpolated rather than lost.
    """

    def __init__(self, settings: SimSettings, steps: int, first_row: NDArray[np.float64]
                 ) -> None:
        s = settings
        out_dt = 1.0 / s.output_rate_hz
        t_first = s.settle_m / s.speed_mps
        n_out = max(int(math.floor((steps * s.dt_s - t_first) / out_dt)) + 1, 0)
        self.settings = settings
        self.steps = steps
        self.t_grid = t_first + out_dt * np.arange(n_out)
        self.out = np.zeros((n_out, first_row.size))
        self._prev = np.asarray(first_row, dtype=np.float64)[None, :]
        self._k = 0

    def add(self, rows: NDArray[np.float64]) -> None:
        """Interpolate the grid points up to the last of ``rows`` (consecutive steps)."""
        if not len(rows):
            return
        block = np.vstack((self._prev, rows))
        hi = int(np.searchsorted(self.t_grid, block[-1, 0] + 1e-12, side='right'))
        k = self._k
        if hi > k:
            for col in range(1, block.shape[1]):
                self.out[k:hi, col] = np.interp(self.t_grid[k:hi], block[:, 0], block[:, col])
            self.out[k:hi, 0] = self.t_grid[k:hi]
            self._k = hi
        self._prev = rows[-1:]

    @property
    def t_s(self) -> NDArray[np.float64]:
        """The output times recorded so far."""
        return self.out[:self._k, 0]

    def result(self, *, static_wheel_load_n: float, contact_losses: int,
               probes: tuple[tuple[float, float, NDArray[np.bool_] | None], ...] = ()
               ) -> SimResult:
        """The histories recorded so far as a :class:`SimResult`.

        Parameters
        ----------
        static_wheel_load_n : float
            The static load of one wheel [N].
        contact_losses : int
            Steps in which some wheel lost contact.
        probes : tuple of (requested_m, chainage_m, rows)
            One per probe, in the order of its columns; ``rows`` selects the output rows at
            which the probe's node stands for its chainage (None: every row).
        """
        out = self.out[:self._k]
        hist = []
        for i, (requested, chainage, rows) in enumerate(probes):
            sel = slice(None) if rows is None else rows
            hist.append(ProbeHistory(requested_m=float(requested), chainage_m=chainage,
                                     t_s=out[sel, 0], rail_m=out[sel, REC_COLUMNS + 2 * i],
                                     slab_m=out[sel, REC_COLUMNS + 2 * i + 1]))
        return SimResult(t_s=out[:, 0], chainage_m=out[:, 0] * self.settings.speed_mps,
                         carbody_acc_mps2=out[:, 1], bogie_acc_mps2=out[:, 2:4],
                         wheel_acc_mps2=out[:, 4:8], contact_force_n=out[:, 8:12],
                         rail_disp_m=out[:, 12:16], static_wheel_load_n=static_wheel_load_n,
                         steps=self.steps, contact_losses=contact_losses, probes=tuple(hist))


def check_profile(profile: Profile, vehicle: SideVehicle, total_m: float) -> None:
    """The profile must reach the leading wheel at the end of a ``total_m`` run."""
    need = total_m + float(vehicle.wheel_offsets_m.max())
    if profile.x_m[-1] < need:
        raise InputError(f'the profile covers {profile.x_m[-1]:.1f} m; the run needs '
                         f'{need:.1f} m')


def wheel_irregularity(profile: Profile, offsets: NDArray[np.float64],
                       travelled_m: NDArray[np.float64], ramp_m: float) -> NDArray[np.float64]:
    """r under each wheel, (steps, 4), ramped in by the distance travelled.

    The ramp is the same factor on every wheel, so every wheel starts on the smooth rail of the
    static solution (ramping by chainage would start the leading wheels part-way in).
    """
    ramp = np.ones_like(travelled_m) if ramp_m == 0 else np.clip(travelled_m / ramp_m, 0.0, 1.0)
    return profile.at(travelled_m[:, None] + offsets[None, :]) * ramp[:, None]


def static_vehicle_state(vehicle: SideVehicle, rail_m: NDArray[np.float64],
                         hertz_n_per_m15: float) -> NDArray[np.float64]:
    """Vehicle displacements in static equilibrium, the rails under the wheels at ``rail_m``.

    Each wheel sits its Hertz compression (W / C_H)^(2/3) below the rail; the bodies above
    follow from K u = weights with the wheels held.
    """
    _, _, kv = vehicle_matrices(vehicle)
    w = static_wheel_loads_n(vehicle)
    u_v = np.zeros(10)
    u_v[6:10] = rail_m + (w / hertz_n_per_m15) ** (2.0 / 3.0)
    free, held = np.arange(6), np.arange(6, 10)
    f_free = gravity_forces(vehicle)[free] - kv[np.ix_(free, held)] @ u_v[held]
    u_v[free] = np.linalg.solve(kv[np.ix_(free, free)], f_free)
    return u_v


def simulate(*, track: TrackModel, vehicle: SideVehicle, profile: Profile, length_m: float,
             settings: SimSettings, probes_m: tuple[float, ...] = ()) -> SimResult:
    """Run the vehicle over ``length_m`` of track (after ``settle_m``) at constant speed.

    ``probes_m`` are run chainages (0 = the carbody centre at the start) at which the rail and
    slab displacements are recorded, at the nearest track node.
    """
    s = settings
    length = positive('length_m', length_m)
    le, period = track.element_m, track.pad_spacing_m
    per = track.elements_per_spacing
    offsets = vehicle.wheel_offsets_m
    span = float(offsets.max() - offsets.min())
    total = s.settle_m + length
    check_profile(profile, vehicle, total)
    n_nodes = int(math.ceil((total + span + 2 * (s.margin_m + s.sponge_m)) / period)) * per + 1
    asm = assemble(track, n_nodes, sponge_m=s.sponge_m)
    nm = Newmark(s.dt_s)
    n = n_nodes * DOF_PER_NODE
    keff = asm.k + nm.a0 * asm.m + nm.a1 * asm.c
    chol = sla.cholesky_banded(to_banded_upper(keff, HALF_BANDWIDTH), lower=False)
    # unit-load responses of the rail DOFs near the wheels, computed on first use
    zcache: dict[int, NDArray[np.float64]] = {}

    def zcol(dof: int) -> NDArray[np.float64]:
        col = zcache.get(dof)
        if col is None:
            unit = np.zeros(n)
            unit[dof] = 1.0
            col = zcache[dof] = sla.cho_solve_banded((chol, False), unit)
        return col

    mv, cv, kv = vehicle_matrices(vehicle)
    keff_v_inv = np.linalg.inv(kv + nm.a0 * mv + nm.a1 * cv)
    h_w = keff_v_inv[:, 6:10]
    h_ww = h_w[6:10]
    fg = gravity_forces(vehicle)
    ch = s.hertz_n_per_m15

    # node 0 (on a pad) lies sponge_m + margin_m behind the rear wheel at the start
    x0 = -(s.sponge_m + s.margin_m - float(offsets.min()))   # run chainage of node 0

    def contact_geometry(s_centre: float) -> list[tuple[NDArray[np.int64], NDArray[np.float64]]]:
        out = []
        for off in offsets:
            xw = s_centre + off - x0
            el = int(xw // le)
            if el < 0 or el >= n_nodes - 1:
                raise InputError('a wheel left the track window (internal error)')
            nf = shape_functions(xw / le - el, le)
            idx = np.array([el * 6 + RAIL, el * 6 + RAIL + 1, (el + 1) * 6 + RAIL,
                            (el + 1) * 6 + RAIL + 1])
            out.append((idx, nf))
        return out

    probe_nodes = []
    for xp in probes_m:
        k = int(round((xp - x0) / le))
        if not (math.isfinite(xp) and 0 <= k < n_nodes):
            raise InputError(f'probe at {xp!r} m is off the simulated track '
                             f'({x0:.1f} to {x0 + (n_nodes - 1) * le:.1f} m)')
        probe_nodes.append(k)
    probe_dofs = np.array([k * 6 + off for k in probe_nodes for off in (RAIL, SLAB)],
                          dtype=np.int64)

    # static equilibrium on the smooth track
    w_static = static_wheel_loads_n(vehicle)
    geo = contact_geometry(0.0)
    f_track = np.zeros(n)
    for (idx, nf), w in zip(geo, w_static):
        f_track[idx] += nf * w
    u_t = sla.cho_solve_banded((sla.cholesky_banded(to_banded_upper(asm.k, HALF_BANDWIDTH),
                                                    lower=False), False), f_track)
    u_v = static_vehicle_state(vehicle, np.array([nf @ u_t[idx] for idx, nf in geo]), ch)
    v_t, a_t = np.zeros(n), np.zeros(n)
    v_v, a_v = np.zeros(10), np.zeros(10)
    forces = w_static.copy()

    steps = int(math.ceil(total / s.speed_mps / s.dt_s))
    first = np.concatenate(([0.0], np.zeros(7), w_static,
                            [nf @ u_t[idx] for idx, nf in geo], u_t[probe_dofs]))
    recorder = OutputRecorder(s, steps, first)
    rows: list[NDArray[np.float64]] = []
    losses = 0
    behind = 0                                   # rail DOFs below this have been passed
    for step in range(1, steps + 1):
        t = step * s.dt_s
        sc = s.speed_mps * t
        geo = contact_geometry(sc)
        rhs_t = asm.m @ (nm.a0 * u_t + nm.a2 * v_t + nm.a3 * a_t) + asm.c @ (
            nm.a1 * u_t + nm.a4 * v_t + nm.a5 * a_t)
        u0 = sla.cho_solve_banded((chol, False), rhs_t)
        rhs_v = fg + mv @ (nm.a0 * u_v + nm.a2 * v_v + nm.a3 * a_v) + cv @ (
            nm.a1 * u_v + nm.a4 * v_v + nm.a5 * a_v)
        v0 = keff_v_inv @ rhs_v
        zmat = np.stack([sum(zcol(int(i)) * w for i, w in zip(idx, nf)) for idx, nf in geo],
                        axis=1)                                  # (n, 4) track response
        rear = int(geo[-1][0][0])
        if rear > behind:                                        # forget passed columns
            for d in [d for d in zcache if d < rear]:
                del zcache[d]
            behind = rear
        a_mat = h_ww.copy()
        d0 = np.empty(4)
        r_w = wheel_irregularity(profile, offsets, np.array([sc]), s.ramp_m)[0]
        for j, (idx, nf) in enumerate(geo):
            a_mat[j] += nf @ zmat[idx]
            d0[j] = v0[6 + j] - nf @ u0[idx] - r_w[j]
        f = forces
        for _ in range(NEWTON_MAX_ITER):                         # Newton on F
            delta = d0 - a_mat @ f
            pos = np.maximum(delta, 0.0)
            res = f - ch * pos ** 1.5
            jac = np.eye(4) + (1.5 * ch * np.sqrt(pos))[:, None] * a_mat
            step_f = np.linalg.solve(jac, res)
            f = np.maximum(f - step_f, 0.0)
            if np.max(np.abs(step_f)) < NEWTON_RTOL * max(1.0, float(np.max(np.abs(f)))):
                break
        forces = f
        if np.any(f <= 0.0):
            losses += 1
        u_t_new = u0 + zmat @ f
        u_v_new = v0 - h_w @ f
        v_t, a_t = nm.update(u_t_new, u_t, v_t, a_t)
        v_v, a_v = nm.update(u_v_new, u_v, v_v, a_v)
        u_t, u_v = u_t_new, u_v_new
        rows.append(np.concatenate(([t], a_v[[0]], a_v[[2, 4]], a_v[6:10], f,
                                    [nf @ u_t[idx] for idx, nf in geo], u_t[probe_dofs])))
        if len(rows) == RECORD_BLOCK or step == steps:
            recorder.add(np.array(rows))
            rows = []
    return recorder.result(static_wheel_load_n=float(w_static[0]), contact_losses=losses,
                           probes=tuple((xp, x0 + k * le, None)
                                        for xp, k in zip(probes_m, probe_nodes)))
