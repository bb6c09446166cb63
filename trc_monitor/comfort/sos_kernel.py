"""A compiled one-pass kernel: several biquad cascades and the sums of every time-filtered index.

:func:`filter_and_sum` runs up to a few second-order-section cascades (the weightings of
:mod:`trc_monitor.comfort.filters`) over one record in a single loop, sample by sample, in the
transposed direct form II of :func:`scipy.signal.sosfilt` (the same state ``zi``, so the two are
interchangeable mid-record). On the filtered samples it accumulates, without keeping them:

* the sum of squares of each cascade per block of ``n_block`` samples (C_c, block W_z);
* for one chosen cascade (ISO 2631-1): the total of squares (a_w), of fourth powers (VDV), the
  peak square, and the maximum of the running mean square (MTVV): linear over the last
  ``n_tau`` samples (ISO 2631-1 eq. 2) or exponential (eq. 3).

It is plain arithmetic, the same operations as the numpy path, in one compiled loop (numba):
one read of the record instead of one per filter and per index.
"""
from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def filter_sum_kernel(x: NDArray[np.float64], sos: NDArray[np.float64],
                      n_sec: NDArray[np.int64], zi: NDArray[np.float64], n_block: int,
                      block_sq: NDArray[np.float64], iso_k: int, linear: bool, n_tau: int,
                      alpha: float, gain: float, ring: NDArray[np.float64],
                      acc: NDArray[np.float64]) -> None:
    """The loop itself: state in ``zi``, ``ring`` and ``acc`` (updated in place).

    ``acc`` holds sum_sq, sum_q, peak_sq, best, the running value, the ring position and the
    samples seen, so a caller can carry a run over several calls (the block sums start at
    block 0 of each call).
    """
    n_curves = sos.shape[0]
    fill = 0
    blk = 0
    sum_sq = acc[0]
    sum_q = acc[1]
    peak_sq = acc[2]
    best = acc[3]
    run = acc[4]
    pos = int(acc[5])
    seen = int(acc[6])
    for i in range(x.size):
        xi = x[i]
        for k in range(n_curves):
            v = xi
            for s in range(n_sec[k]):
                y = sos[k, s, 0] * v + zi[k, s, 0]
                zi[k, s, 0] = sos[k, s, 1] * v - sos[k, s, 4] * y + zi[k, s, 1]
                zi[k, s, 1] = sos[k, s, 2] * v - sos[k, s, 5] * y
                v = y
            if blk < block_sq.shape[1]:
                block_sq[k, blk] += v * v
            if k == iso_k:
                sq = v * v
                sum_sq += sq
                sum_q += sq * sq
                if sq > peak_sq:
                    peak_sq = sq
                if linear:
                    run += sq - ring[pos]
                    ring[pos] = sq
                    pos += 1
                    if pos == n_tau:
                        pos = 0
                        run = 0.0                 # re-sum the window: no drift
                        for j in range(n_tau):
                            run += ring[j]
                    if seen + 1 >= n_tau and run > best:
                        best = run
                else:
                    run = alpha * run + gain * sq
                    if run > best:
                        best = run
        seen += 1
        fill += 1
        if fill == n_block:
            fill = 0
            blk += 1
    acc[0] = sum_sq
    acc[1] = sum_q
    acc[2] = peak_sq
    acc[3] = best
    acc[4] = run
    acc[5] = pos
    acc[6] = seen


def filter_and_sum(x: NDArray[np.float64], soss: list[NDArray[np.float64]],
                   zis: list[NDArray[np.float64]], *, n_block: int, iso_index: int,
                   linear: bool, n_tau: int, tau_s: float,
                   fs: float) -> tuple[NDArray[np.float64], dict[str, float]]:
    """One pass of ``soss`` over ``x`` (1-D, validated) from the states ``zis``.

    Returns the per-block sums of squares, shape ``(len(soss), x.size // n_block)``, and the
    ISO 2631-1 sums of cascade ``iso_index``: ``sum_sq``, ``sum_q`` (fourth powers),
    ``peak_sq`` and ``best``: the largest linear running *sum* of ``n_tau`` squares (once
    ``n_tau`` samples are in), or the largest exponential running mean square.
    """
    n_curves = len(soss)
    width = max(s.shape[0] for s in soss)
    sos = np.zeros((n_curves, width, 6))
    zi = np.zeros((n_curves, width, 2))
    n_sec = np.zeros(n_curves, dtype=np.int64)
    for k, (s, z) in enumerate(zip(soss, zis)):
        sos[k, :s.shape[0]] = s
        zi[k, :s.shape[0]] = np.asarray(z).reshape(s.shape[0], 2)
        n_sec[k] = s.shape[0]
    block_sq = np.zeros((n_curves, x.size // n_block))
    acc = np.zeros(7)
    ring = np.zeros(max(n_tau, 1))
    alpha = float(np.exp(-1.0 / (tau_s * fs)))
    filter_sum_kernel(np.ascontiguousarray(x, dtype=np.float64), sos, n_sec, zi, int(n_block),
                      block_sq, int(iso_index), bool(linear), int(n_tau), alpha,
                      1.0 / (tau_s * fs), ring, acc)
    sums = {'sum_sq': float(acc[0]), 'sum_q': float(acc[1]), 'peak_sq': float(acc[2]),
            'best': float(acc[3])}
    return block_sq, sums
