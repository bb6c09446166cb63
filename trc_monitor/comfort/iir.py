"""Biquad cascades filtered a block at a time with numpy alone (no scipy.signal, no compiler).

A cascade of second-order sections (the layout of :func:`scipy.signal.sosfilt`, transposed
direct form II) is one linear system with two states per section, the same numbers as
``sosfilt``'s ``zi``::

    s[n + 1] = A s[n] + B x[n],    y[n] = C s[n] + D x[n].

Over a block of L samples that starts in the state s0, by superposition::

    y[n] = sum_{k <= n} h[n - k] x[k] + C A^n s0,    h[0] = D, h[j] = C A^(j - 1) B,
    s[L] = A^L s0 + sum_k A^(L - 1 - k) B x[k].

The first term is the block's linear convolution with the first L samples of the impulse
response, done with the FFT (two transforms of 2L per block); the others are products with
matrices computed once per filter (:class:`BlockPlan`). The state carries from block to block
and from call to call, so any chunking gives the same samples as one call, and the same samples
as ``sosfilt`` (to rounding: the tests compare both with a long-double recursion).

The state is carried in **balanced coordinates** (the realisation whose controllability and
observability Gramians are equal and diagonal): in the sections' own coordinates the
weightings' near-double poles at 0.4 Hz make C A^n reach about 100 and A^L about 90, and a
7 g step then left errors of 2e-9 of C_c in the next block; balanced, both are below 0.3 and
the error is 2e-11 (measured against a long-double recursion). :meth:`BlockPlan.to_state`
and :meth:`BlockPlan.to_zi` convert at the ends; a stream keeps the balanced state.

A constant offset (gravity) would cost accuracy in the FFT: the weightings' impulse responses
sum to zero from large parts of both signs. Each call therefore filters ``x - c`` from the
state shifted by ``c`` times the steady state, with ``c`` the row's first sample, and adds
``c`` times the DC gain back (zero for every weighting here). This is exact for a linear
system and keeps the error near 1e-13 of the output with 9.81 m/s^2 present (the plain
recursion of ``sosfilt`` loses about 2e-11 there).

Why: ``sosfilt`` lives in :mod:`scipy.signal`, whose import costs 0.7-1 s, most of a short
``trc replay``; a compiled loop costs numba's start-up. This module costs the numpy FFT.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

#: Samples per block: two rFFTs of 1024 points per 512 samples (measured: about 25 ns a sample
#: for a five-section cascade, against about 30 ns for ``sosfilt``; longer blocks were slower).
BLOCK = 512
#: Blocks transformed together (8192 samples: faster than larger batches, temporaries ~0.4 MB).
BLOCKS_AT_ONCE = 16
#: A tail shorter than this is convolved directly (np.convolve) instead of by FFT.
DIRECT_MAX = 96


@dataclass(frozen=True, eq=False)
class BlockPlan:
    """What one cascade needs for block filtering (read-only arrays; see the module text).

    ``a``, ``a_block``: A and A^L; ``h``: the first L impulse-response samples and ``h_f`` its
    rFFT of 2L points; ``ca``: the rows C A^n, n < L, shape (L, m); ``g``: the columns
    A^(L - 1 - k) B, k < L, shape (m, L); ``steady``: the state under a unit constant input
    (m,) and ``dc_gain`` the output then. All in the balanced coordinates ``s``, with
    ``zi.ravel() = t @ s`` and ``s = t_inv @ zi.ravel()``.
    """

    block: int
    a: NDArray[np.float64]
    a_block: NDArray[np.float64]
    h: NDArray[np.float64]
    h_f: NDArray[np.complex128]
    ca: NDArray[np.float64]
    g: NDArray[np.float64]
    steady: NDArray[np.float64]
    dc_gain: float
    t: NDArray[np.float64]
    t_inv: NDArray[np.float64]
    powers: dict[int, NDArray[np.float64]] = field(default_factory=dict, repr=False)
    """``A^r`` of the tails met so far (``np.linalg.matrix_power``, kept: the same matrix)."""

    def power(self, r: int) -> NDArray[np.float64]:
        """``A^r``, kept for the first 64 tail lengths ``r`` met (a stream meets a few)."""
        p = self.powers.get(r)
        if p is None:
            p = np.linalg.matrix_power(self.a, r)
            p.setflags(write=False)
            if len(self.powers) < 64:
                self.powers[r] = p
        return p

    def to_state(self, zi: NDArray[np.float64]) -> NDArray[np.float64]:
        """Balanced states (k, m) from ``zi`` rows (k, m) in the sections' layout."""
        return np.asarray(zi, dtype=np.float64) @ self.t_inv.T

    def to_zi(self, state: NDArray[np.float64]) -> NDArray[np.float64]:
        """The inverse of :meth:`to_state`."""
        return np.asarray(state, dtype=np.float64) @ self.t.T


def state_space(sos: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                   NDArray[np.float64], float]:
    """(A, B, C, D) of a cascade; the state is ``zi`` flattened section by section.

    Each section, with input u and output y = b0 u + z1, updates (transposed direct form II)
    ``z1 <- (b1 - a1 b0) u - a1 z1 + z2`` and ``z2 <- (b2 - a2 b0) u - a2 z1``; the input of
    the next section is this one's output. The input of the current section is carried as
    ``cu . s + du x``.
    """
    sec = np.asarray(sos, dtype=np.float64)
    m = 2 * sec.shape[0]
    a_m, b_v = np.zeros((m, m)), np.zeros(m)
    cu, du = np.zeros(m), 1.0
    for i, row in enumerate(sec):
        b0, b1, b2, a1, a2 = (row[0] / row[3], row[1] / row[3], row[2] / row[3],
                              row[4] / row[3], row[5] / row[3])
        r1, r2 = 2 * i, 2 * i + 1
        a_m[r1] = (b1 - a1 * b0) * cu
        a_m[r1, r1] -= a1
        a_m[r1, r2] += 1.0
        b_v[r1] = (b1 - a1 * b0) * du
        a_m[r2] = (b2 - a2 * b0) * cu
        a_m[r2, r1] -= a2
        b_v[r2] = (b2 - a2 * b0) * du
        cu = b0 * cu
        cu[r1] += 1.0
        du = b0 * du
    return a_m, b_v, cu, float(du)


def steady_state(sos: NDArray[np.float64]) -> NDArray[np.float64]:
    """``zi`` (n_sections, 2) after a unit input held for ever (as ``scipy.signal.sosfilt_zi``).

    In a section at rest under a constant input u the output is g u, g = sum(b) / sum(a);
    then ``z1 = (g - b0) u`` and ``z2 = (b2 - a2 g) u``, and the next section's input is g u.
    """
    sec = np.asarray(sos, dtype=np.float64)
    zi = np.zeros((sec.shape[0], 2))
    u = 1.0
    for i, row in enumerate(sec):
        b, a = row[:3] / row[3], row[3:] / row[3]
        g = float(b.sum() / a.sum())
        zi[i] = ((g - b[0]) * u, (b[2] - a[2] * g) * u)
        u *= g
    return zi


def balancing(a_m: NDArray[np.float64], b_v: NDArray[np.float64], c_v: NDArray[np.float64]
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(T, T^-1) of the balanced realisation (square-root method), or identities.

    The Gramians solve ``P = A P A' + B B'`` and ``Q = A' Q A + C' C`` (as Kronecker systems:
    m <= 20 here); with ``P = Lp Lp'``, ``Q = Lq Lq'`` and ``Lq' Lp = U S V'``,
    ``T = Lp V S^-1/2`` and ``T^-1 = S^-1/2 U' Lq'``. A system that is not minimal (a Gramian
    not positive definite) keeps its own coordinates.
    """
    m = a_m.shape[0]
    eye = np.eye(m)
    try:
        p = np.linalg.solve(np.eye(m * m) - np.kron(a_m, a_m), np.outer(b_v, b_v).ravel())
        q = np.linalg.solve(np.eye(m * m) - np.kron(a_m.T, a_m.T), np.outer(c_v, c_v).ravel())
        lp = np.linalg.cholesky((p.reshape(m, m) + p.reshape(m, m).T) / 2.0)
        lq = np.linalg.cholesky((q.reshape(m, m) + q.reshape(m, m).T) / 2.0)
        u, hsv, vt = np.linalg.svd(lq.T @ lp)
    except np.linalg.LinAlgError:
        return eye, eye
    if not np.all(np.isfinite(hsv)) or hsv.min() <= 1e-10 * hsv.max():
        return eye, eye
    root = np.sqrt(hsv)
    return (lp @ vt.T) / root, (u.T @ lq.T) / root[:, None]


def _plan(sos: NDArray[np.float64], block: int) -> BlockPlan:
    a0, b0, c0, d = state_space(sos)
    t, t_inv = balancing(a0, b0, c0)
    a_m, b_v, c_v = t_inv @ a0 @ t, t_inv @ b0, c0 @ t
    m = a_m.shape[0]
    ca = np.empty((block, m))
    gr = np.empty((block, m))           # gr[j] = A^j B
    c, g = c_v.copy(), b_v.copy()
    for n in range(block):
        ca[n] = c
        gr[n] = g
        c = c @ a_m
        g = a_m @ g
    h = np.empty(block)
    h[0] = d
    h[1:] = gr[:-1] @ c_v
    sec = np.asarray(sos, dtype=np.float64)
    gain = float(np.prod(sec[:, :3].sum(axis=1) / sec[:, 3:].sum(axis=1)))
    plan = BlockPlan(block=block, a=a_m, a_block=np.linalg.matrix_power(a_m, block), h=h,
                     h_f=np.fft.rfft(h, 2 * block), ca=ca, g=np.ascontiguousarray(gr[::-1].T),
                     steady=t_inv @ steady_state(sec).reshape(-1), dc_gain=gain, t=t,
                     t_inv=t_inv)
    for arr in (plan.a, plan.a_block, plan.h, plan.h_f, plan.ca, plan.g, plan.steady, plan.t,
                plan.t_inv):
        arr.setflags(write=False)
    return plan


@lru_cache(maxsize=32)
def _cached_plan(key: bytes, shape: tuple[int, int], block: int) -> BlockPlan:
    return _plan(np.frombuffer(key, dtype=np.float64).reshape(shape), block)


def block_plan(sos: NDArray[np.float64], block: int = BLOCK) -> BlockPlan:
    """The :class:`BlockPlan` of ``sos`` (cached by its coefficients; about 0.4 MB each)."""
    sec = np.ascontiguousarray(sos, dtype=np.float64)
    return _cached_plan(sec.tobytes(), (int(sec.shape[0]), int(sec.shape[1])), int(block))


def _zero_state_tail(x: NDArray[np.float64], h: NDArray[np.float64]) -> NDArray[np.float64]:
    """Linear convolution of each row of ``x`` (r samples) with ``h[:r]``, first r samples."""
    r = x.shape[-1]
    if r <= DIRECT_MAX:
        return np.stack([np.convolve(row, h[:r])[:r] for row in x])
    nfft = 1 << int(2 * r - 1).bit_length()
    return np.fft.irfft(np.fft.rfft(x, nfft, axis=-1) * np.fft.rfft(h[:r], nfft), nfft,
                        axis=-1)[:, :r]


def filter_rows(plan: BlockPlan, x: NDArray[np.float64],
                state: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Filter each row of ``x`` (k, n) from its state (k, m); return (y (k, n), final state).

    States are balanced (:meth:`BlockPlan.to_state`). ``x`` must be finite (the callers
    validate); ``state`` is not modified.
    """
    return filter_rows_shared([plan], x, [state])[0]


def filter_rows_shared(plans: list[BlockPlan], x: NDArray[np.float64],
                       states: list[NDArray[np.float64]]
                       ) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """:func:`filter_rows` of several cascades on the same rows ``x``, one result per plan.

    Each result is that of ``filter_rows(plan, x, state)`` (the same operations on the same
    numbers); the forward transforms of the blocks, which depend on ``x`` alone, are computed
    once for all the plans (they must have one block length).
    """
    k, n = x.shape
    if n == 0:
        return [(np.zeros((k, 0)), np.array(st, dtype=np.float64)) for st in states]
    c = x[:, :1].copy()                 # the offset taken out (module text)
    xc = x - c
    spectra: dict[tuple[int, int], NDArray[np.complex128]] = {}
    out = []
    for plan, state in zip(plans, states):
        y, s = _rows(plan, xc, np.asarray(state, dtype=np.float64) - c * plan.steady, spectra)
        if plan.dc_gain != 0.0:
            y += c * plan.dc_gain
        out.append((y, s + c * plan.steady))
    return out


def filter_jobs(x: NDArray[np.float64],
                jobs: list[tuple[BlockPlan, int, NDArray[np.float64]]],
                out: list[NDArray[np.float64]] | None = None
                ) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Several cascades on rows of ``x`` (r, n): ``jobs`` are ``(plan, row, state (1, m))``.

    Each result ``(y (1, n), final state)`` is that of ``filter_rows(plan, x[row:row + 1],
    state)``, the same operations on the same numbers: the offset of each row, the blocks'
    products with the plan's matrices (one row at a time, the shapes of :func:`filter_rows`,
    so the same BLAS calls) and the state recursion as there. What is shared is what depends
    on one row alone and is computed row by row inside one call: the forward transforms of
    all rows in one ``rfft`` call and the inverse transforms of all jobs in one ``irfft``
    call (numpy's pocketfft transforms each row of a batch on its own; the tests compare
    both forms). ``out`` gives a (1, n) array per job to write ``y`` into.
    """
    k, n = x.shape
    if out is None:
        out = [np.empty((1, n)) for _ in jobs]
    if n == 0:
        return [(y, np.array(st, dtype=np.float64)) for y, (_, _, st) in zip(out, jobs)]
    c = x[:, :1].copy()                 # the offset taken out (module text)
    xc = x - c
    offs = [c[row:row + 1] for _, row, _ in jobs]
    states = [np.asarray(st, dtype=np.float64) - o * plan.steady
              for (plan, _, st), o in zip(jobs, offs)]
    big = jobs[0][0].block
    if any(plan.block != big for plan, _, _ in jobs):
        raise ValueError('filter_jobs needs plans of one block length')
    done = 0
    while n - done >= big:
        nb = min((n - done) // big, BLOCKS_AT_ONCE)
        xb = xc[:, done:done + nb * big].reshape(k, nb, big)
        # the blocks zero-padded here rather than by rfft's n: the same input to the same
        # transform, taken by numpy's vectorised path (several rows at once)
        pad = np.zeros((k, nb, 2 * big))
        pad[:, :, :big] = xb
        xf = np.fft.rfft(pad, axis=-1)
        prod = np.empty((len(jobs), nb, big + 1), dtype=np.complex128)
        for j, (plan, row, _) in enumerate(jobs):
            np.multiply(xf[row], plan.h_f, out=prod[j])
        yb = np.fft.irfft(prod, 2 * big, axis=-1)
        for j, (plan, row, _) in enumerate(jobs):
            u = xb[row] @ plan.g.T                          # (nb, m)
            a_block_t = plan.a_block.T
            s = states[j]
            seq = []
            for ub in u:
                seq.append(s)
                s = s @ a_block_t
                s += ub
            states[j] = s
            np.add(yb[j, :, :big], np.concatenate(seq) @ plan.ca.T,
                   out=out[j][0, done:done + nb * big].reshape(nb, big))
        done += nb * big
    r = n - done
    result = []
    for j, (plan, row, _) in enumerate(jobs):
        s, y = states[j], out[j]
        if r:
            xr = xc[row:row + 1, done:]
            y[:, done:] = _zero_state_tail(xr, plan.h) + s @ plan.ca[:r].T
            s = s @ plan.power(r).T + xr @ plan.g[:, big - r:].T
        if plan.dc_gain != 0.0:
            y += offs[j] * plan.dc_gain
        result.append((y, s + offs[j] * plan.steady))
    return result


def _rows(plan: BlockPlan, x: NDArray[np.float64], s: NDArray[np.float64],
          spectra: dict[tuple[int, int], NDArray[np.complex128]]
          ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    k, n = x.shape
    big = plan.block
    y = np.empty((k, n))
    a_block_t = plan.a_block.T
    done = 0
    while n - done >= big:
        nb = min((n - done) // big, BLOCKS_AT_ONCE)
        xb = x[:, done:done + nb * big].reshape(k, nb, big)
        xf = spectra.get((done, big))
        if xf is None:
            xf = spectra[done, big] = np.fft.rfft(xb, 2 * big, axis=-1)
        yb = np.fft.irfft(xf * plan.h_f, 2 * big, axis=-1)[..., :big]
        u = xb @ plan.g.T                                  # (k, nb, m)
        starts = np.empty_like(u)
        for b in range(nb):
            starts[:, b] = s
            s = s @ a_block_t + u[:, b]
        # y = the zero-state part + the part from the block starts, written in place
        np.add(yb, starts @ plan.ca.T, out=y[:, done:done + nb * big].reshape(k, nb, big))
        done += nb * big
    r = n - done
    if r:
        xr = x[:, done:]
        y[:, done:] = _zero_state_tail(xr, plan.h) + s @ plan.ca[:r].T
        s = s @ plan.power(r).T + xr @ plan.g[:, big - r:].T
    return y, s


def sosfilt(sos: NDArray[np.float64], x: NDArray[np.float64], zi: NDArray[np.float64]
            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The same call as ``scipy.signal.sosfilt(sos, x, axis=-1, zi=zi)``, block by block.

    Parameters
    ----------
    sos : ndarray, shape (n_sections, 6)
    x : ndarray, shape (..., n)
        Finite samples; the last axis is time.
    zi : ndarray, shape (n_sections, ..., 2)
        The state before the first sample (``sosfilt``'s layout).

    Returns
    -------
    y : ndarray, shape of ``x``
    zf : ndarray, shape of ``zi``
    """
    a = np.asarray(x, dtype=np.float64)
    lead = a.shape[:-1]
    rows = a.reshape(int(np.prod(lead, dtype=np.int64)), a.shape[-1])
    nsec = int(np.shape(sos)[0])
    plan = block_plan(sos)
    s0 = np.moveaxis(np.asarray(zi, dtype=np.float64).reshape(nsec, -1, 2), 1, 0)
    y, s = filter_rows(plan, rows, plan.to_state(s0.reshape(rows.shape[0], 2 * nsec)))
    zf = np.moveaxis(plan.to_zi(s).reshape(rows.shape[0], nsec, 2), 0, 1).reshape(nsec, *lead, 2)
    return y.reshape(a.shape), zf
