"""FRA vertical track irregularity: the PSD of paper eq. 8 and the random series of eq. 9-11.

**The PSD and its normalisation (decided here; docs/interaction-model.md).** Eq. 8 has the shape
``A W2^2 (w^2 + W1^2) / (w^4 (w^2 + W2^2))`` of Fryba's form of the FRA spectra, which is written
for the spatial frequency n in **cycles/m**, with W1 = 0.0233 m^-1, W2 = 0.131 m^-1 and A in m^3:
2.75e-8, 1.57e-8 and 0.98e-8 for classes 4, 5 and 6 (comfort-and-track-facts.md, after Fryba
1996). We read it as a **one-sided** PSD in m^2/(cycle/m), so the variance is its integral over
n > 0.

**The series.** For a one-sided PSD G(n) a random-phase sum has the right variance when each
cosine has amplitude sqrt(2 G(n_k) dn). Eq. 9 writes 2 sqrt(S dw): that is the same sum for a
two-sided S = G/2, so we use ``r(x) = sum_k sqrt(2 G(n_k) dn) cos(2 pi n_k x + theta_k)``,
n_k = n_min + (k - 0.5) dn (eq. 10), wavelengths 0.5-40 m and 2500 terms (eq. 11), theta_k
uniform on [0, 2 pi) from a seeded generator. The test estimates the one-sided PSD of a generated
profile (Welch) and finds G(n) inside the band.

**Its evaluation.** On the uniform grid x_j = j dx with the uniformly spaced n_k the sum is a
chirp-z transform, ``sum_k c_k w^(jk)`` with ``w = exp(2 pi i dn dx)``, which Bluestein's
identity ``jk = (j^2 + k^2 - (j - k)^2) / 2`` turns into one convolution, done by FFT
(:func:`cosine_series`): O((N + K) log) instead of the N K cosines of the plain sum, and the
same numbers to rounding (the test compares it with the plain sum).

**The amplitude limits** of §4.1 (9, 5 and 2 mm for high, medium, low) are applied by scaling:
when max |r| over the simulated length exceeds the class limit, the whole profile is multiplied
by limit / max |r|, which keeps the spectral shape (clipping would add harmonics). The factor is
returned with the profile.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.fft
from numpy.typing import ArrayLike, NDArray

from trc_monitor.base.errors import InputError
from trc_monitor.base.severity import FRA_CLASS, LIMIT_MM, SEVERITIES
from trc_monitor.base.validate import choice, count, finite_array, positive

OMEGA1_PER_M = 0.0233
OMEGA2_PER_M = 0.131
#: Fryba's A for FRA classes 1-6, m^3
FRA_A_M3 = {1: 15.53e-8, 2: 8.85e-8, 3: 4.92e-8, 4: 2.75e-8, 5: 1.57e-8, 6: 0.98e-8}
LAMBDA_MIN_M, LAMBDA_MAX_M, N_TERMS = 0.5, 40.0, 2500
#: Grid points per FFT block of :func:`cosine_series` (bounds its memory), at least.
SERIES_BLOCK = 4096


def fra_psd(n_per_m: ArrayLike, fra_class: int) -> NDArray[np.float64]:
    """One-sided vertical-profile PSD of an FRA class, m^2/(cycle/m), n in cycles/m (eq. 8)."""
    if fra_class not in FRA_A_M3:
        raise InputError(f'{fra_class=} must be an FRA class 1-6')
    n = finite_array('n_per_m', n_per_m)
    if np.any(n <= 0):
        raise InputError('n_per_m must be > 0')
    a = FRA_A_M3[fra_class]
    return a * OMEGA2_PER_M ** 2 * (n ** 2 + OMEGA1_PER_M ** 2) / (
        n ** 4 * (n ** 2 + OMEGA2_PER_M ** 2))


@dataclass(frozen=True, kw_only=True)
class Profile:
    """A vertical rail profile r(x) in m, sampled on a chainage grid in m."""

    x_m: NDArray[np.float64]
    r_m: NDArray[np.float64]
    scale: float = 1.0            # the factor the amplitude limit applied (1: none)
    source: str = ''

    def at(self, x_m: ArrayLike) -> NDArray[np.float64]:
        """The irregularity at ``x_m`` (linear interpolation; the end values beyond the ends).

        Parameters
        ----------
        x_m : array_like
            Chainages of the profile [m].

        Returns
        -------
        ndarray
            r [m], the shape of ``x_m``.
        """
        return np.interp(np.asarray(x_m, dtype=np.float64), self.x_m, self.r_m)


def random_profile(*, length_m: float, severity: str, seed: int, dx_m: float = 0.05,
                   n_terms: int = N_TERMS, limit: bool = True) -> Profile:
    """A seeded FRA profile over [0, length_m] of the class of ``severity`` (eq. 9-11)."""
    choice('severity', severity, SEVERITIES)
    length = positive('length_m', length_m)
    dx = positive('dx_m', dx_m)
    terms = count('n_terms', n_terms)
    rng = np.random.default_rng(seed)
    n_min, n_max = 1.0 / LAMBDA_MAX_M, 1.0 / LAMBDA_MIN_M
    dn = (n_max - n_min) / terms
    n = n_min + (np.arange(1, terms + 1) - 0.5) * dn
    amp = np.sqrt(2.0 * fra_psd(n, FRA_CLASS[severity]) * dn)
    theta = rng.uniform(0.0, 2.0 * math.pi, terms)
    x = np.arange(0.0, length + dx / 2, dx)
    r = cosine_series(amp, theta, n0_per_m=float(n[0]), dn_per_m=dn, dx_m=dx, n_points=x.size)
    scale = 1.0
    peak = float(np.max(np.abs(r)))
    lim = LIMIT_MM[severity] * 1e-3
    if limit and peak > lim:
        scale = lim / peak
        r *= scale
    return Profile(x_m=x, r_m=r, scale=scale,
                   source=f'FRA class {FRA_CLASS[severity]} ({severity}), seed {seed}')


def cosine_series(amp: ArrayLike, phase: ArrayLike, *, n0_per_m: float, dn_per_m: float,
                  dx_m: float, n_points: int) -> NDArray[np.float64]:
    """The sum ``r_j = sum_k amp_k cos(2 pi n_k x_j + phase_k)`` on a uniform grid, by FFT.

    ``n_k = n0 + k dn`` and ``x_j = j dx``: with ``c_k = amp_k exp(i phase_k)`` and
    ``w = exp(2 pi i dn dx)``, ``r_j = Re[exp(2 pi i n0 x_j) sum_k c_k w^(jk)]``, a chirp-z
    transform. Bluestein's ``jk = (j^2 + k^2 - (j - k)^2) / 2`` makes the inner sum
    ``w^(j^2/2) sum_k (c_k w^(k^2/2)) w^(-(j-k)^2/2)``, a convolution with the chirp
    ``w^(-m^2/2)`` (Rabiner, Schafer and Rader, The chirp z-transform algorithm, 1969). The grid
    goes in blocks of about :data:`SERIES_BLOCK` points; each block's start is taken into the
    coefficients, so the chirp's phases stay small and the memory is bounded.

    Parameters
    ----------
    amp, phase : array_like
        Amplitudes and phases [rad] of the K terms (same length, finite).
    n0_per_m : float
        Spatial frequency of the first term [cycles/m].
    dn_per_m : float
        Spacing of the frequencies, > 0 [cycles/m].
    dx_m : float
        Grid step, > 0 [m].
    n_points : int
        Grid points N, >= 1 (x from 0 to (N - 1) dx).

    Returns
    -------
    ndarray
        r, shape (N,); equal to the plain double sum to rounding, in O((N + K) log(N + K)).
    """
    a = finite_array('amp', amp)
    ph = finite_array('phase', phase)
    if a.ndim != 1 or ph.shape != a.shape or a.size < 1:
        raise InputError(f'amp and phase must be 1-D of one length >= 1, not {a.shape} and '
                         f'{ph.shape}')
    dn, dx = positive('dn_per_m', dn_per_m), positive('dx_m', dx_m)
    if not math.isfinite(n0_per_m):
        raise InputError(f'{n0_per_m=} must be finite')
    k_terms, total = a.size, count('n_points', n_points)
    size = scipy.fft.next_fast_len(SERIES_BLOCK + k_terms - 1)
    block = size - k_terms + 1                          # grid points per FFT block
    alpha = 2.0 * math.pi * dn * dx
    k = np.arange(k_terms, dtype=np.float64)
    j = np.arange(block, dtype=np.float64)
    m = np.arange(size, dtype=np.float64)
    m[size - k_terms + 1:] -= size                      # lags -(K-1)..-1 wrap to the end
    chirp_f = scipy.fft.fft(np.exp(-0.5j * alpha * m * m))
    pre = 0.5 * alpha * k * k
    post = np.exp(1j * (2.0 * math.pi * n0_per_m * dx * j + 0.5 * alpha * j * j))
    nk = n0_per_m + dn * k
    out = np.empty(total)
    for j0 in range(0, total, block):
        xb = j0 * dx
        cyc = np.mod(nk * xb, 1.0)                     # the block start, in whole cycles off
        c = a * np.exp(1j * (2.0 * math.pi * cyc + ph + pre))
        conv = scipy.fft.ifft(scipy.fft.fft(c, size) * chirp_f)
        nb = min(block, total - j0)
        out[j0:j0 + nb] = (post[:nb] * conv[:nb]).real
    return out


def read_profile(path: str | Path) -> Profile:
    """A measured profile: CSV with header ``chainage_m,amplitude_mm``, chainage increasing."""
    p = Path(path)
    try:
        rows = list(csv.reader(p.open(newline='', encoding='utf-8')))
    except OSError as err:
        raise InputError(f'{p}: cannot read the profile: {err}') from err
    if not rows or [c.strip() for c in rows[0][:2]] != ['chainage_m', 'amplitude_mm']:
        raise InputError(f'{p}: the header must be chainage_m,amplitude_mm')
    xs, rs = [], []
    for i, row in enumerate(rows[1:], start=2):
        try:
            xs.append(float(row[0]))
            rs.append(float(row[1]) * 1e-3)
        except (IndexError, ValueError) as err:
            raise InputError(f'{p}: line {i}: {row!r} is not two numbers') from err
    x, r = np.array(xs), np.array(rs)
    if x.size < 2 or not np.all(np.isfinite(x)) or not np.all(np.isfinite(r)):
        raise InputError(f'{p}: needs at least 2 finite rows')
    if np.any(np.diff(x) <= 0):
        k = int(np.flatnonzero(np.diff(x) <= 0)[0]) + 3
        raise InputError(f'{p}: line {k}: chainage does not increase')
    return Profile(x_m=x, r_m=r, source=str(p))


def extend_profile(profile: Profile, *, start_m: float, end_m: float, taper_m: float = 10.0,
                   dx_m: float = 0.05) -> Profile:
    """A measured profile made to cover ``[start_m, end_m]`` (line chainage).

    Beyond its ends the rail is taken as smooth (r = 0), joined to the first and the last
    measured value by a half-cosine over ``taper_m`` outside the measured range, so the measured
    values themselves are never changed and no step excites the vehicle. A profile that covers
    the segment plus the wheel span on each side is not affected by this at all.
    """
    x0, x1 = float(profile.x_m[0]), float(profile.x_m[-1])
    xs, rs = [profile.x_m], [profile.r_m]
    if start_m < x0:
        xb = np.arange(start_m, x0, dx_m)
        w = np.clip((xb - (x0 - taper_m)) / taper_m, 0.0, 1.0)
        xs.insert(0, xb)
        rs.insert(0, profile.r_m[0] * 0.5 * (1 - np.cos(np.pi * w)))
    if end_m > x1:
        xa = np.arange(x1 + dx_m, end_m + dx_m, dx_m)
        w = np.clip((x1 + taper_m - xa) / taper_m, 0.0, 1.0)
        xs.append(xa)
        rs.append(profile.r_m[-1] * 0.5 * (1 - np.cos(np.pi * w)))
    return Profile(x_m=np.concatenate(xs), r_m=np.concatenate(rs), scale=profile.scale,
                   source=profile.source + (f' (smooth rail beyond {x0:g}-{x1:g} m)'
                                            if start_m < x0 or end_m > x1 else ''))
