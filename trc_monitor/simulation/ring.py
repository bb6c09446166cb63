"""The fast solver: the same model on a closed ring of track, with a compiled step loop.

**What is the same as ``solver.simulate``** (the plain reference solver, kept for the tests):
the track and vehicle matrices, the Newmark average-acceleration step, the affine split of each
step into ``u_track = u0 + Z F`` and ``u_vehicle = v0 - H F``, Hertz's law with loss of contact
solved by Newton's method, the static start and the ramp-in of the irregularity.

**What differs: the track is a ring.** The vehicle runs round a closed stretch of ``ring_gap_m``
plus its own length, whose last node is joined to its first (periodic boundary conditions), and
the irregularity under each wheel is still taken at its true chainage. The track is periodic
with the fastening spacing, so the ring is one fixed linear system: it has no ends to reflect,
needs no absorbing zones and no shifting of state, and it is as stable as the reference. The
one approximation is that the front wheel meets, ``ring_gap_m`` after the rear wheel left it,
what is left of the track's vibration; the gap is chosen so that this does not change W_z
(tested against the long fixed track of the reference solver; docs/interaction-model.md). A
window that moves with the vehicle by shifting the state (drop a spacing at the rear, add one at
the front) was tried first and rejected: with absorbing zones at its ends it goes unstable
within seconds at 50-100 km/h, and without them its ends reflect.

**The ring's linear algebra.** The ring matrix is banded apart from the 6 x 6 block joining the
last node to the first. Node 0 is the border: with the chain of nodes 1..N-1 factorised once
(banded Cholesky), a solve is one banded solve plus a 6 x 6 Schur-complement correction. The
unit-load responses Z of the rail DOFs repeat round the ring with the fastening spacing, so
those of one spacing are computed once and rolled. The step loop is compiled with numba; the
run goes in chunks of steps, so the solver's memory does not grow with the run (only the
recorded histories do).
"""
from __future__ import annotations

import math

import numba
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import positive
from trc_monitor.simulation.irregularity import Profile
from trc_monitor.simulation.solver import (
    GAMMA,
    NEWTON_MAX_ITER,
    NEWTON_RTOL,
    REC_COLUMNS,
    RECORD_BLOCK,
    Newmark,
    OutputRecorder,
    SimResult,
    SimSettings,
    check_profile,
    static_vehicle_state,
    wheel_irregularity,
)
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

D = DOF_PER_NODE


@numba.njit(cache=True)
def _band_matvec_add(ab: NDArray[np.float64], x: NDArray[np.float64],
                     y: NDArray[np.float64]) -> None:  # pragma: no cover - compiled
    """y += A x for symmetric A in upper banded storage ab[u + i - j, j] = A[i, j]."""
    u = ab.shape[0] - 1
    n = x.shape[0]
    for j in range(n):
        xj = x[j]
        acc = ab[u, j] * xj
        for i in range(max(0, j - u), j):
            a = ab[u + i - j, j]
            y[i] += a * xj
            acc += a * x[i]
        y[j] += acc


@numba.njit(cache=True)
def _chol_solve(cb: NDArray[np.float64], b: NDArray[np.float64]) -> None:  # pragma: no cover
    """Solve U^T U x = b in place, U upper banded as scipy.linalg.cholesky_banded returns it."""
    u = cb.shape[0] - 1
    n = b.shape[0]
    for j in range(n):
        s = b[j]
        for i in range(max(0, j - u), j):
            s -= cb[u + i - j, j] * b[i]
        b[j] = s / cb[u, j]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, min(n, i + u + 1)):
            s -= cb[u + i - j, j] * b[j]
        b[i] = s / cb[u, i]


@numba.njit(cache=True)
def _solve4(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Gaussian elimination with partial pivoting for the small Newton system."""
    n = b.shape[0]
    m = a.copy()
    x = b.copy()
    for k in range(n):
        p = k
        for r in range(k + 1, n):
            if abs(m[r, k]) > abs(m[p, k]):
                p = r
        if p != k:
            for c in range(n):
                m[k, c], m[p, c] = m[p, c], m[k, c]
            x[k], x[p] = x[p], x[k]
        for r in range(k + 1, n):
            f = m[r, k] / m[k, k]
            for c in range(k, n):
                m[r, c] -= f * m[k, c]
            x[r] -= f * x[k]
    for k in range(n - 1, -1, -1):
        s = x[k]
        for c in range(k + 1, n):
            s -= m[k, c] * x[c]
        x[k] = s / m[k, k]
    return x


@numba.njit(cache=True)
def _ring_matvec_add(ab: NDArray[np.float64], wrap: NDArray[np.float64],
                     x: NDArray[np.float64], y: NDArray[np.float64]) -> None:  # pragma: no cover
    """y += A x for the ring matrix: its band, and the block joining the last node to node 0."""
    _band_matvec_add(ab, x, y)
    n = x.shape[0]
    for i in range(D):
        for j in range(D):
            w = wrap[i, j]
            y[i] += w * x[n - D + j]
            y[n - D + j] += w * x[i]


@numba.njit(cache=True)
def _ring_solve(chol: NDArray[np.float64], y_border: NDArray[np.float64],
                s_inv: NDArray[np.float64], b01: NDArray[np.float64],
                b0n: NDArray[np.float64], b: NDArray[np.float64]) -> None:  # pragma: no cover
    """Solve K x = b in place; node 0 is the border of the chain of nodes 1..N-1."""
    n = b.shape[0]
    inner = b[D:]
    _chol_solve(chol, inner)
    r = np.empty(D)
    for i in range(D):
        acc = b[i]
        for j in range(D):
            acc -= b01[i, j] * inner[j] + b0n[i, j] * inner[n - 2 * D + j]
        r[i] = acc
    x0 = s_inv @ r
    for k in range(n - D):
        acc = 0.0
        for j in range(D):
            acc += y_border[k, j] * x0[j]
        inner[k] -= acc
    for i in range(D):
        b[i] = x0[i]


@numba.njit(cache=True)
def _zval(z0: NDArray[np.float64], row: int, dof: int, per_dofs: int) -> float:  # pragma: no cover
    """Z[row, dof] for a rail DOF, from the responses of the first spacing (rolled)."""
    n = z0.shape[0]
    m = dof // per_dofs
    base = dof - m * per_dofs
    col = (base // D) * 2 + (base % D)
    r = row - m * per_dofs
    if r < 0:
        r += n
    return z0[r, col]


@numba.njit(cache=True)
def _run_chunk(state_t: NDArray[np.float64], state_v: NDArray[np.float64],
               forces: NDArray[np.float64], mb: NDArray[np.float64], mw: NDArray[np.float64],
               cb: NDArray[np.float64], cw: NDArray[np.float64], chol: NDArray[np.float64],
               y_border: NDArray[np.float64], s_inv: NDArray[np.float64],
               b01: NDArray[np.float64], b0n: NDArray[np.float64], z0: NDArray[np.float64],
               mv: NDArray[np.float64], cv: NDArray[np.float64], kinv_v: NDArray[np.float64],
               fg: NDArray[np.float64], pos0: NDArray[np.float64], irr: NDArray[np.float64],
               step0: int, dt: float, speed: float, le: float, ring_m: float, per: int,
               ch: float, coef: NDArray[np.float64], rec: NDArray[np.float64],
               probe_dofs: NDArray[np.int64], newton_max_iter: int,
               newton_rtol: float) -> int:  # pragma: no cover - compiled
    """Advance ``irr.shape[0]`` steps; returns the number of steps with a loss of contact."""
    a0, a1, a2, a3, a4, a5 = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5]
    ut, vt, at = state_t[0], state_t[1], state_t[2]
    uv, vv, av = state_v[0], state_v[1], state_v[2]
    n = ut.shape[0]
    n_nodes = n // D
    per_dofs = per * D
    p = np.empty(n)
    q = np.empty(n)
    u0 = np.empty(n)
    rhs_v = np.empty(10)
    pv = np.empty(10)
    qv = np.empty(10)
    idx = np.empty((4, 4), dtype=np.int64)
    nf = np.empty((4, 4))
    amat = np.empty((4, 4))
    d0 = np.empty(4)
    jac = np.empty((4, 4))
    res = np.empty(4)
    losses = 0
    for s in range(irr.shape[0]):
        t = (step0 + s + 1) * dt
        for i in range(n):
            p[i] = a0 * ut[i] + a2 * vt[i] + a3 * at[i]
            q[i] = a1 * ut[i] + a4 * vt[i] + a5 * at[i]
            u0[i] = 0.0
        _ring_matvec_add(mb, mw, p, u0)
        _ring_matvec_add(cb, cw, q, u0)
        _ring_solve(chol, y_border, s_inv, b01, b0n, u0)
        for i in range(10):
            pv[i] = a0 * uv[i] + a2 * vv[i] + a3 * av[i]
            qv[i] = a1 * uv[i] + a4 * vv[i] + a5 * av[i]
        for i in range(10):
            acc = fg[i]
            for k in range(10):
                acc += mv[i, k] * pv[k] + cv[i, k] * qv[k]
            rhs_v[i] = acc
        v0 = kinv_v @ rhs_v
        for j in range(4):                          # contact geometry on the ring
            xw = (pos0[j] + speed * t) % ring_m
            el = int(xw // le)
            if el >= n_nodes:
                el = n_nodes - 1
            xi = xw / le - el
            nf[j, 0] = 1 - 3 * xi ** 2 + 2 * xi ** 3
            nf[j, 1] = le * (xi - 2 * xi ** 2 + xi ** 3)
            nf[j, 2] = 3 * xi ** 2 - 2 * xi ** 3
            nf[j, 3] = le * (-xi ** 2 + xi ** 3)
            nxt = (el + 1) % n_nodes
            idx[j, 0] = el * D + RAIL
            idx[j, 1] = el * D + RAIL + 1
            idx[j, 2] = nxt * D + RAIL
            idx[j, 3] = nxt * D + RAIL + 1
        for j in range(4):
            r = 0.0
            for i in range(4):
                r += nf[j, i] * u0[idx[j, i]]
            d0[j] = v0[6 + j] - r - irr[s, j]
            for k in range(4):
                acc = kinv_v[6 + j, 6 + k]
                for i in range(4):
                    for m in range(4):
                        acc += nf[j, i] * nf[k, m] * _zval(z0, idx[j, i], idx[k, m], per_dofs)
                amat[j, k] = acc
        f = forces.copy()
        for _ in range(newton_max_iter):            # Newton on the four contact forces
            big = 1.0
            for j in range(4):
                delta = d0[j]
                for k in range(4):
                    delta -= amat[j, k] * f[k]
                pos = delta if delta > 0.0 else 0.0
                res[j] = f[j] - ch * pos ** 1.5
                g = 1.5 * ch * math.sqrt(pos)
                for k in range(4):
                    jac[j, k] = g * amat[j, k]
                jac[j, j] += 1.0
                big = max(big, abs(f[j]))
            step = _solve4(jac, res)
            worst = 0.0
            for j in range(4):
                f[j] = max(f[j] - step[j], 0.0)
                worst = max(worst, abs(step[j]))
            if worst < newton_rtol * big:
                break
        lost = False
        for j in range(4):
            forces[j] = f[j]
            if f[j] <= 0.0:
                lost = True
        if lost:
            losses += 1
        for j in range(4):                          # u_track = u0 + Z F
            for m in range(4):
                w = f[j] * nf[j, m]
                dof = idx[j, m]
                mm = dof // per_dofs
                base = dof - mm * per_dofs
                col = (base // D) * 2 + (base % D)
                sh = mm * per_dofs
                for i in range(sh, n):
                    u0[i] += w * z0[i - sh, col]
                for i in range(sh):
                    u0[i] += w * z0[i - sh + n, col]
        for i in range(n):                          # Newmark update of the track
            an = a0 * (u0[i] - ut[i]) - a2 * vt[i] - a3 * at[i]
            vt[i] += dt * ((1.0 - GAMMA) * at[i] + GAMMA * an)
            at[i] = an
            ut[i] = u0[i]
        for i in range(10):
            un = v0[i]
            for j in range(4):
                un -= kinv_v[i, 6 + j] * f[j]
            an = a0 * (un - uv[i]) - a2 * vv[i] - a3 * av[i]
            vv[i] += dt * ((1.0 - GAMMA) * av[i] + GAMMA * an)
            av[i] = an
            uv[i] = un
        rec[s, 0] = t
        rec[s, 1] = av[0]
        rec[s, 2] = av[2]
        rec[s, 3] = av[4]
        for j in range(4):
            rec[s, 4 + j] = av[6 + j]
            rec[s, 8 + j] = f[j]
            r = 0.0
            for i in range(4):
                r += nf[j, i] * ut[idx[j, i]]
            rec[s, 12 + j] = r
        first_probe = rec.shape[1] - probe_dofs.size    # after the REC_COLUMNS columns
        for i in range(probe_dofs.size):
            rec[s, first_probe + i] = ut[probe_dofs[i]]
    return losses


def ring_matrices(track: TrackModel, n_nodes: int) -> tuple[sp.csr_matrix, sp.csr_matrix,
                                                            sp.csr_matrix]:
    """(M, C, K) of a ring of ``n_nodes`` nodes: a chain of n_nodes + 1 whose last node is
    folded onto node 0 (its second rail pad there removed)."""
    if n_nodes % track.elements_per_spacing:
        raise InputError(f'{n_nodes=} must be a multiple of elements_per_spacing')
    asm = assemble(track, n_nodes + 1)
    n = n_nodes * D
    last = n_nodes * D
    fold = sp.vstack([sp.identity(n, format='csr'),
                      sp.hstack([sp.identity(D, format='csr'),
                                 sp.csr_matrix((D, n - D))])]).tocsr()
    pad = sp.lil_matrix((n + D, n + D))
    out = []
    for name, value in (('m', 0.0), ('c', track.pad_damping_n_s_per_m),
                        ('k', track.pad_stiffness_n_per_m)):
        pad[:, :] = 0.0
        ir, is_ = last + RAIL, last + SLAB
        pad[ir, ir] = pad[is_, is_] = value
        pad[ir, is_] = pad[is_, ir] = -value
        a = getattr(asm, name) - pad.tocsr()
        out.append((fold.T @ a @ fold).tocsr())
    return out[0], out[1], out[2]


def _split(a: sp.csr_matrix) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Band (upper storage, wrap removed) and the wrap block A[0:D, n-D:n] of a ring matrix."""
    n = a.shape[0]
    wrap = a[:D, n - D:].toarray()
    band = a.tolil()
    band[:D, n - D:] = 0.0
    band[n - D:, :D] = 0.0
    return to_banded_upper(band.tocsr(), HALF_BANDWIDTH), wrap


def simulate_ring(*, track: TrackModel, vehicle: SideVehicle, profile: Profile,
                  length_m: float, settings: SimSettings, ring_gap_m: float = 60.0,
                  probes_m: tuple[float, ...] = ()) -> SimResult:
    """Run the vehicle over ``length_m`` of track (after ``settle_m``) on a ring of track.

    Same inputs and result as :func:`trc_monitor.simulation.solver.simulate` (the reference);
    ``ring_gap_m`` is the free track between the rear wheel and the front wheel round the ring.
    A probe's ring node stands for its chainage only while the vehicle is near: from half the
    gap before the front wheel reaches it until half the gap after the rear wheel has passed,
    so its history covers that pass (``ProbeHistory.t_s``).
    """
    s = settings
    length = positive('length_m', length_m)
    gap = positive('ring_gap_m', ring_gap_m)
    le, period, per = track.element_m, track.pad_spacing_m, track.elements_per_spacing
    offsets = vehicle.wheel_offsets_m
    span = float(offsets.max() - offsets.min())
    total = s.settle_m + length
    check_profile(profile, vehicle, total)
    n_nodes = int(math.ceil((span + gap) / period)) * per
    ring_m = n_nodes * le
    m_r, c_r, k_r = ring_matrices(track, n_nodes)
    n = n_nodes * D
    dt = s.dt_s
    nm = Newmark(dt)
    coef, a0, a1 = nm.coefficients, nm.a0, nm.a1
    keff = (k_r + a0 * m_r + a1 * c_r).tocsr()
    inner = keff[D:, D:]
    chol = sla.cholesky_banded(to_banded_upper(inner, HALF_BANDWIDTH), lower=False)
    k_i0 = keff[D:, :D].toarray()
    y_border = sla.cho_solve_banded((chol, False), k_i0)
    s_inv = np.linalg.inv(keff[:D, :D].toarray() - k_i0.T @ y_border)
    b01 = keff[:D, D:2 * D].toarray()
    b0n = keff[:D, n - D:].toarray()
    mb, mw = _split(m_r)
    cb, cw = _split(c_r)
    z0 = np.zeros((n, 2 * per))
    for k in range(per):
        for r in (0, 1):
            e = np.zeros(n)
            e[k * D + RAIL + r] = 1.0
            _ring_solve(chol, y_border, s_inv, b01, b0n, e)
            z0[:, 2 * k + r] = e

    mv, cv, kv = vehicle_matrices(vehicle)
    kinv_v = np.asarray(np.linalg.inv(kv + a0 * mv + a1 * cv), dtype=np.float64)
    fg = gravity_forces(vehicle)
    ch = s.hertz_n_per_m15

    # ring position of each wheel at t = 0: the rear wheel at node 0
    pos0 = offsets - offsets.min()
    w_static = static_wheel_loads_n(vehicle)
    f_track = np.zeros(n)
    geo = []
    for x, w in zip(pos0, w_static):
        el = int(x // le)
        nfv = shape_functions(x / le - el, le)
        nxt = (el + 1) % n_nodes
        idx = np.array([el * D + RAIL, el * D + RAIL + 1, nxt * D + RAIL, nxt * D + RAIL + 1])
        geo.append((idx, nfv))
        f_track[idx] += nfv * w
    state_t = np.zeros((3, n))
    state_t[0] = spla.spsolve(k_r.tocsc(), f_track)
    state_v = np.zeros((3, 10))
    state_v[0] = static_vehicle_state(vehicle,
                                      np.array([nfv @ state_t[0][idx] for idx, nfv in geo]), ch)
    forces = w_static.copy()

    probe_nodes, probe_x = [], []
    for xp in probes_m:
        if not math.isfinite(xp):
            raise InputError(f'probe at {xp!r} m must be a finite chainage')
        rp = xp - float(offsets.min())
        k = int(round(rp / le))
        probe_x.append(xp + (k * le - rp))
        probe_nodes.append(k % n_nodes)
    probe_dofs = np.array([k * D + off for k in probe_nodes for off in (RAIL, SLAB)],
                          dtype=np.int64)
    nrec = REC_COLUMNS + probe_dofs.size

    steps = int(math.ceil(total / s.speed_mps / dt))
    first = np.zeros(nrec)                   # the state at t = 0 (rest, static)
    first[8:12] = w_static
    first[12:16] = [nfv @ state_t[0][idx] for idx, nfv in geo]
    first[REC_COLUMNS:] = state_t[0][probe_dofs]
    recorder = OutputRecorder(s, steps, first)
    losses = 0
    for c0 in range(0, steps, RECORD_BLOCK):
        m = min(RECORD_BLOCK, steps - c0)
        sc = s.speed_mps * np.arange(c0 + 1, c0 + 1 + m, dtype=np.float64) * dt
        irr = wheel_irregularity(profile, offsets, sc, s.ramp_m)
        rec = np.empty((m, nrec))
        losses += _run_chunk(state_t, state_v, forces, mb, mw, cb, cw, chol, y_border, s_inv,
                             b01, b0n, z0, mv, cv, kinv_v, fg, pos0, irr, c0, dt, s.speed_mps,
                             le, ring_m, per, ch, coef, rec, probe_dofs, NEWTON_MAX_ITER,
                             NEWTON_RTOL)
        recorder.add(rec)
    half = 0.5 * (ring_m - span)
    sc = recorder.t_s * s.speed_mps               # the carbody centre on the output grid
    probes = tuple((probes_m[i], xp, (xp >= sc + offsets.min() - half)
                    & (xp <= sc + offsets.max() + half)) for i, xp in enumerate(probe_x))
    return recorder.result(static_wheel_load_n=float(w_static[0]), contact_losses=losses,
                           probes=probes)
