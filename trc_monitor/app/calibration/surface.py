"""The fit: a quadratic response surface of log W_z over the free parameters, and its misfit.

Why a surface and not a direct optimiser. One model evaluation is segments x speeds x seeds
traverses of several seconds each, and its seed mean is noisy. All the candidates run on the same
seeds (common random numbers, as ``trc study`` does), so the differences between candidates are
the parameters', not the rails'. A fixed design is known before it starts, so every traverse
runs in parallel on Dask and is stored under its key (an interrupted fit resumes). The surface,
one per (segment, speed), is fitted to log W_z in log parameters scaled to [-1, 1] by their
bounds; the misfit is then cheap, so its minimum and the profile of each parameter are exact on
the surface. A confirmation run at the optimum checks the surface against the model itself.

The misfit of measurement i is (W_i(theta) - w_i) / sigma_i with
sigma_i^2 = s_i^2 (1 + 1/n) + u_i^2: s_i the model's standard deviation over the n seeds (a field
run is one rail, so it sits about s_i from the model's mean; the mean itself is s_i / sqrt(n)
uncertain) and u_i the measurement's own uncertainty. The equally-good range of a parameter is
where its profile misfit (the others re-optimised) is within 1 of the minimum: a 68 % interval
for one parameter when the sigmas are right (within 4: 95 %).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

PROFILE_POINTS = 41
DELTA_CHI2 = 1.0          # one parameter's 68 % interval
DELTA_CHI2_95 = 4.0       # and its 95 % interval


def design(p: int) -> NDArray[np.float64]:
    """The design points in the unit box [-1, 1]^p: 5 levels for one parameter, else a
    face-centred central composite design (2^p corners, 2p axial points, the centre), which
    determines every coefficient of a quadratic."""
    if p < 1:
        raise ValueError(f'{p=} must be >= 1')
    if p == 1:
        return np.array([[-1.0], [-0.5], [0.0], [0.5], [1.0]])
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=p)))
    axial = np.vstack([np.eye(p), -np.eye(p)])
    return np.vstack([corners, axial, np.zeros((1, p))])


def features(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Columns of a full quadratic in ``u`` (n, p): 1, u_j, u_j u_k for j <= k."""
    u = np.atleast_2d(u)
    cols = [np.ones(len(u))] + [u[:, j] for j in range(u.shape[1])]
    cols += [u[:, j] * u[:, k] for j in range(u.shape[1]) for k in range(j, u.shape[1])]
    return np.column_stack(cols)


@dataclass(frozen=True, kw_only=True)
class Surface:
    """Quadratic surfaces of log W_z, one column per (segment, speed) case."""

    coef: NDArray[np.float64]        # (n_features, n_cases)
    rms_log: NDArray[np.float64]     # lack of fit per case, in log W_z

    def wz(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """W_z of every case at unit point(s) ``u``: (n_points, n_cases)."""
        return np.exp(features(u) @ self.coef)


def fit_surface(u: NDArray[np.float64], wz_mean: NDArray[np.float64],
                weights: NDArray[np.float64] | None = None) -> Surface:
    """Least-squares quadratic of log ``wz_mean`` (n_points, n_cases) at points ``u``,
    optionally weighted per point; ``rms_log`` is the (weighted) lack of fit."""
    x = features(u)
    y = np.log(wz_mean)
    w = np.ones(len(u)) if weights is None else np.asarray(weights, dtype=float)
    sw = np.sqrt(w)[:, None]
    coef = np.asarray(np.linalg.lstsq(x * sw, y * sw, rcond=None)[0], dtype=np.float64)
    dof = max(len(u) - x.shape[1], 1)
    rms = np.sqrt(np.sum(w[:, None] * (x @ coef - y) ** 2, axis=0) / np.sum(w) * len(u) / dof)
    return Surface(coef=coef, rms_log=rms)


@dataclass(frozen=True, kw_only=True)
class Misfit:
    """Sum over the fitted measurements of ((W(u) - w) / sigma)^2 on a surface."""

    surface: Surface
    case_index: NDArray[np.int64]     # for each measurement, its column in the surface
    wz: NDArray[np.float64]
    sigma: NDArray[np.float64]

    def __call__(self, u: NDArray[np.float64]) -> float:
        model = self.surface.wz(np.asarray(u, dtype=float))[0, self.case_index]
        return float(np.sum(((model - self.wz) / self.sigma) ** 2))


def _best(f: Misfit, starts: NDArray[np.float64], fixed: dict[int, float]
          ) -> tuple[NDArray[np.float64], float]:
    """The minimum of ``f`` over the box with the coordinates of ``fixed`` held."""
    p = starts.shape[1]
    free = [j for j in range(p) if j not in fixed]

    def full(x: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.empty(p)
        for j, v in fixed.items():
            out[j] = v
        out[free] = x
        return out

    if not free:
        u = full(np.empty(0))
        return u, f(u)
    best_u, best = None, np.inf
    for s in starts:
        r = minimize(lambda x: f(full(x)), s[free], method='L-BFGS-B',
                     bounds=[(-1.0, 1.0)] * len(free))
        if r.fun < best:
            best_u, best = full(r.x), float(r.fun)
    assert best_u is not None
    return best_u, best


@dataclass(frozen=True, kw_only=True)
class FitResult:
    """The optimum on the surface and each parameter's equally-good range (unit scale)."""

    u_best: NDArray[np.float64]
    chi2_min: float
    ranges: list[tuple[float, float]]        # unit scale, per parameter (68 %)
    ranges95: list[tuple[float, float]]      # the same at 95 %
    profiles: list[NDArray[np.float64]]      # (PROFILE_POINTS, 2): u_j, profile chi2


def fit(f: Misfit, starts: NDArray[np.float64]) -> FitResult:
    """Minimise the misfit from every start and profile each parameter."""
    u_best, chi2 = _best(f, starts, {})
    starts = np.vstack([starts, u_best])
    profiles = []
    grid = np.linspace(-1.0, 1.0, PROFILE_POINTS)
    for j in range(starts.shape[1]):
        runs = [_best(f, starts, {j: g}) for g in grid]
        prof = np.array([c for _, c in runs])
        k = int(np.argmin(prof))
        if prof[k] < chi2:          # a profile found a lower point: the optimum moves there
            u_best, chi2 = runs[k][0], float(prof[k])
        profiles.append(np.column_stack([grid, prof]))
    return FitResult(u_best=u_best, chi2_min=chi2, ranges=_ranges(profiles, chi2, DELTA_CHI2),
                     ranges95=_ranges(profiles, chi2, DELTA_CHI2_95), profiles=profiles)


def _ranges(profiles: list[NDArray[np.float64]], chi2: float, delta: float
            ) -> list[tuple[float, float]]:
    """Where each profile is within ``delta`` of the minimum (grid resolution)."""
    out = []
    for prof in profiles:
        inside = prof[prof[:, 1] <= chi2 + delta, 0]
        if inside.size == 0:                     # the minimum falls between grid points
            k = int(np.argmin(prof[:, 1]))
            inside = prof[k:k + 1, 0]
        out.append((float(inside.min()), float(inside.max())))
    return out
