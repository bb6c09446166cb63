"""Every time-filtered index of one carbody channel in one call (the batch path).

Vertical: Wb for EN 12299 C_cz, Wk for ISO 2631-1 and B_v for the time-filtered W_z. Lateral:
Wd for C_cy and for ISO 2631-1 (one filter pass serves both), and B_h. All the filters and
every sum run in one compiled pass over the record (:mod:`trc_monitor.comfort.sos_kernel`, the
recursion of :func:`scipy.signal.sosfilt`, so the same numbers as
:func:`~trc_monitor.comfort.filters.weight` to rounding); no weighted copy of the record is kept.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.enums import Direction
from trc_monitor.base.errors import InputError
from trc_monitor.base.validate import choice, finite_array, positive
from trc_monitor.comfort.en12299 import BLOCK_S, block_samples
from trc_monitor.comfort.filters import initial_state, weighting_sos
from trc_monitor.comfort.iso2631 import RUNNING, Iso2631Result, result_from
from trc_monitor.comfort.sos_kernel import filter_and_sum
from trc_monitor.comfort.sperling import check_rate_and_length, wz_from_rms

_CURVES = {'vertical': ('Wb', 'Wk', 'sperling_vertical'),
           'lateral': ('Wd', 'Wd', 'sperling_lateral')}


@dataclass(frozen=True, kw_only=True)
class RecordIndices:
    """The indices of one channel: per 5 s block and for the whole record."""

    direction: str
    fs_hz: float
    cc_mps2: NDArray[np.float64]
    """EN 12299 C_c of each complete 5 s block (Wb vertical, Wd lateral)."""
    wz_time: NDArray[np.float64]
    """Eq. 7 W_z of each block from the B(f)-filtered signal."""
    iso: Iso2631Result
    """ISO 2631-1 a_w, MTVV, VDV, crest factor and the basic-method flag (whole record)."""


def record_indices(x: ArrayLike, fs: float, *, direction: Direction = 'vertical',
                   block_s: float = BLOCK_S, tau_s: float = 1.0,
                   running: str = 'linear') -> RecordIndices:
    """EN 12299 C_c blocks, ISO 2631-1 evaluation and time-filtered W_z of one 1-D record.

    Parameters
    ----------
    x : array_like
        Carbody acceleration in m/s^2, 1-D, uniformly sampled (gravity may be present).
    fs : float
        Sample rate in Hz, >= 60, with ``block_s * fs`` whole.
    direction : {'vertical', 'lateral'}
        Which weightings (module docstring).
    block_s : float
        The C_c / W_z block, 5 s (EN 12299).
    tau_s, running
        The ISO 2631-1 running RMS behind MTVV (:func:`~trc_monitor.comfort.iso2631.running_rms`).
    """
    choice('direction', direction, _CURVES)
    a = finite_array('x', x)
    if a.ndim != 1:
        raise InputError(f'x must be 1-D, got shape {a.shape}')
    fs = check_rate_and_length(fs, a.size)
    n = block_samples(fs, block_s)
    choice('running', running, RUNNING)
    tau_s = positive('tau_s', tau_s)
    n_tau = int(round(tau_s * fs))
    if n_tau < 1 or n_tau > a.size:
        raise InputError(f'{tau_s=:g} s is {n_tau} samples at fs={fs:g} Hz; the record has '
                         f'{a.size}')
    curves = list(dict.fromkeys(_CURVES[direction]))      # Wd serves C_cy and ISO once
    cc_i, iso_i, b_i = (curves.index(c) for c in _CURVES[direction])
    soss = [np.array(weighting_sos(c, fs)) for c in curves]
    zis = [initial_state(sos, a[0], 'steady') for sos in soss]
    block_sq, sums = filter_and_sum(a, soss, zis, n_block=n, iso_index=iso_i,
                                    linear=running == 'linear', n_tau=n_tau, tau_s=tau_s, fs=fs)
    best, sum_sq, peak_sq, sum_q = sums['best'], sums['sum_sq'], sums['peak_sq'], sums['sum_q']
    mtvv = float(np.sqrt(max(best, 0.0) / (n_tau if running == 'linear' else 1.0)))
    iso = result_from(curve=curves[iso_i], duration_s=a.size / fs,
                      aw_mps2=float(np.sqrt(sum_sq / a.size)), peak_mps2=float(np.sqrt(peak_sq)),
                      mtvv_mps2=mtvv, vdv_mps175=float((sum_q / fs) ** 0.25))
    rms = np.sqrt(block_sq / n)
    return RecordIndices(direction=direction, fs_hz=fs, cc_mps2=rms[cc_i],
                         wz_time=np.asarray(wz_from_rms(rms[b_i]), dtype=np.float64), iso=iso)
