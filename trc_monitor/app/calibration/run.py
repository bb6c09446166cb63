"""Running a calibration: its traverses on Dask, stored per case, then the fit.

Every traverse (a design point x segment x speed x seed) is a :class:`CalCase` with a content key
(the vehicle and track it simulates, the segment and its rail, the speed, the seed, the model
version and the settings). The results go to ``OUT/cases/<key>.json`` through the store of
``trc study`` (:class:`~trc_monitor.app.study.run.ResultStore`) and run through the same
Dask client (:func:`~trc_monitor.app.cluster.dask_results`): local or ``--scheduler``,
resumable, the driver alone writing.
"""
from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from trc_monitor.app.calibration.measurements import Measurement
from trc_monitor.app.calibration.params import FreeParameter, apply
from trc_monitor.app.calibration.surface import FitResult, Misfit, design, fit, fit_surface
from trc_monitor.app.cluster import WORKER_WAIT_S, dask_results, worker_wait
from trc_monitor.app.study.run import CaseResult, ResultStore
from trc_monitor.base.errors import InputError, TrcError
from trc_monitor.catalog.lines import Line
from trc_monitor.catalog.tracks import TrackSystem
from trc_monitor.catalog.vehicles import Vehicle
from trc_monitor.simulation.model import (
    MODEL_VERSION,
    SimConfig,
    measured_profile,
    simulate_segment,
)

CALIBRATION_VERSION = 'trc-calibrate/1 (CRN quadratic log surface, profile chi2 + 1)'
#: Runs a function over jobs and yields the results (Dask by default; tests may run in process).
Mapper = Callable[[Callable[[Any], Any], Sequence[Any]], Iterable[Any]]
#: Polishing runs at the optimum at most, and the agreement (in sigmas) that ends them.
POLISH_ROUNDS = 3
POLISH_TOL = 0.1
#: The weights of the polished surface: exp(-d^2 / LOCAL_WIDTH^2) + LOCAL_FLOOR, d the unit
#: distance from the optimum (the floor keeps every coefficient determined).
LOCAL_WIDTH = 0.5
LOCAL_FLOOR = 0.05
#: (seed mean, seed std) per (segment, speed) case.
NDArrayPair = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True, kw_only=True)
class CalCase:
    """One traverse of a calibration: a segment of ``line`` at a speed and seed."""

    line: Line
    segment_id: str
    speed_kmh: float
    seed: int
    vehicle: Vehicle
    track: TrackSystem | None          # replaces the segment's track when given
    conf: SimConfig

    def key(self) -> str:
        """A content key: everything the traverse depends on, the model and the settings."""
        seg = next(s for s in self.line.segments if s.segment_id == self.segment_id)
        track = self.track if self.track is not None else seg.track
        blob = json.dumps({
            'kind': 'calibration', 'line': self.line.name, 'line_m': [self.line.start_m,
                                                                     self.line.end_m],
            'segment': [seg.segment_id, seg.start_m, seg.end_m, seg.severity.name,
                        seg.severity_source], 'speed_kmh': self.speed_kmh, 'seed': self.seed,
            'vehicle': asdict(self.vehicle), 'track': asdict(track), 'model': MODEL_VERSION,
            'settings': dict(sorted(self.conf.settings.items()))}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:24]


def run_cal_case(case: CalCase) -> CaseResult:
    """W_z of one calibration traverse (ring solver), as a study's :class:`CaseResult`."""
    t0 = time.perf_counter()
    seg = next(s for s in case.line.segments if s.segment_id == case.segment_id)
    if case.track is not None:
        seg = replace(seg, track=case.track)
    prof = measured_profile(seg, case.vehicle, case.conf) if seg.profile_path else None
    try:
        run = simulate_segment(segment=seg, line=case.line, vehicle=case.vehicle,
                               speed_kmh=case.speed_kmh, seed=case.seed, conf=case.conf,
                               profile=prof)
    except TrcError as err:
        raise InputError(f'calibration case {seg.segment_id} {case.speed_kmh:g} km/h seed '
                         f'{case.seed}: {err}') from err
    return CaseResult(key=case.key(), wz=run.wz, contact_loss_steps=run.contact_loss_steps,
                      wall_s=time.perf_counter() - t0,
                      case={'segment_id': seg.segment_id, 'speed_kmh': case.speed_kmh,
                            'seed': case.seed, 'vehicle': case.vehicle.name,
                            'track': seg.track.name})


def measured_line(line: Line, ms: Iterable[Measurement]) -> Line:
    """``line`` cut to the measured segments, as ``trc simulate --segments`` cuts it: the rails
    are then those of ``trc simulate --segments <the same>``, and a traverse generates the
    rail of those segments only, not of the whole line."""
    ids = {m.segment_id for m in ms}
    return replace(line, segments=tuple(s for s in line.segments if s.segment_id in ids),
                   gaps=())


def dask_mapper(scheduler: str | None, workers: int | None, *,
                worker_wait_s: float = WORKER_WAIT_S) -> Mapper:
    """The Dask path of ``trc study``: an existing scheduler (a first worker waited for at
    most ``worker_wait_s``) or a local cluster."""
    worker_wait(worker_wait_s)

    def run(func: Callable[[Any], Any], jobs: Sequence[Any]) -> Iterator[Any]:
        return dask_results(func, jobs, scheduler=scheduler, workers=workers,
                            worker_wait_s=worker_wait_s)
    return run


def serial_mapper(func: Callable[[Any], Any], jobs: Sequence[Any]) -> Iterator[Any]:
    """In process, one after the other (small cases, tests)."""
    return (func(j) for j in jobs)


@dataclass(frozen=True, kw_only=True)
class Problem:
    """What is being calibrated: the measurements, the model and the free parameters."""

    line: Line
    vehicle: Vehicle                   # with every value filled in (params.full_vehicle)
    track: TrackSystem | None          # the fitted segments' one track, if any track field is free
    params: tuple[FreeParameter, ...]
    measurements: tuple[Measurement, ...]
    seeds: int
    conf: SimConfig

    def cases(self) -> list[tuple[str, float]]:
        """The (segment, speed) pairs to simulate, in a stable order."""
        return sorted({(m.segment_id, m.speed_kmh) for m in self.measurements},
                      key=lambda c: ([s.segment_id for s in self.line.segments].index(c[0]),
                                     c[1]))

    def seeds_of(self, segment_id: str) -> int:
        """A measured rail is one rail: one seed; otherwise ``seeds``."""
        seg = next(s for s in self.line.segments if s.segment_id == segment_id)
        return 1 if seg.profile_path is not None else self.seeds

    def jobs(self, values: tuple[float, ...]) -> list[CalCase]:
        """Every traverse of one candidate (catalog values of the free parameters)."""
        v, t = apply(self.params, values, vehicle=self.vehicle, track=self.track)
        track = t if any(p.kind == 'track' for p in self.params) else None
        return [CalCase(line=self.line, segment_id=s, speed_kmh=sp, seed=k, vehicle=v,
                        track=track, conf=self.conf)
                for s, sp in self.cases() for k in range(self.seeds_of(s))]


def evaluate(problem: Problem, points: list[tuple[float, ...]], out: Path, *, mapper: Mapper,
             progress: Callable[[int, int, str], None] | None = None
             ) -> tuple[list[NDArrayPair], int]:
    """W_z (seed mean and std per case) at each candidate; computes only missing keys.

    Returns
    -------
    list of (mean, std) arrays, one pair per point (length ``len(problem.cases())``), and the
    number of traverses run now.
    """
    store = ResultStore(out)
    per_point = [problem.jobs(p) for p in points]
    every = {c.key(): c for jobs in per_point for c in jobs}
    todo = [c for k, c in every.items() if not store.has(k)]
    done, total = len(every) - len(todo), len(every)
    ran = 0
    if todo:
        for r in mapper(run_cal_case, todo):
            store.put(r)
            ran += 1
            if progress is not None:
                progress(done + ran, total, f'{r.case["segment_id"]} {r.case["speed_kmh"]:g} '
                         f'km/h seed {r.case["seed"]}')
    cases = problem.cases()
    outl = []
    for jobs in per_point:
        wz: dict[tuple[str, float], list[float]] = {c: [] for c in cases}
        for j in jobs:
            wz[(j.segment_id, j.speed_kmh)].append(store.get(j.key()).wz)
        mean = np.array([np.mean(wz[c]) for c in cases])
        std = np.array([np.std(wz[c], ddof=1) if len(wz[c]) > 1 else 0.0 for c in cases])
        outl.append((mean, std))
    return outl, ran



@dataclass(frozen=True, kw_only=True)
class Calibration:
    """A finished calibration: the fit, the model at the default and the optimum, the costs."""

    problem: Problem
    fit: FitResult
    values: tuple[float, ...]                   # fitted, catalog units
    ranges: tuple[tuple[float, float], ...]     # equally-good ranges (68 %), catalog units
    ranges95: tuple[tuple[float, float], ...]   # the same at 95 %
    pinned: tuple[str, ...]                     # per parameter: 'pinned', 'lower bound only'...
    default: NDArrayPair                        # model (mean, std) per case at the default
    fitted: NDArrayPair                         # model (mean, std) per case at the optimum
    surface_at_fit: np.ndarray                  # the surface's W_z per case at the optimum
    surface_rms_log: np.ndarray
    sigma: np.ndarray                           # per measurement
    chi2_default: float
    chi2_fitted: float                          # from the confirmation run
    traverses: int
    traverses_run: int


def _local_weights(u: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """exp(-d^2 / LOCAL_WIDTH^2) + LOCAL_FLOOR, d the unit distance of each point from centre."""
    return np.asarray(np.exp(-np.sum((u - centre) ** 2, axis=1) / LOCAL_WIDTH ** 2)
                      + LOCAL_FLOOR)


def _pinned(lo: float, hi: float) -> str:
    at_lo, at_hi = lo <= -1.0 + 1e-9, hi >= 1.0 - 1e-9
    if at_lo and at_hi:
        return 'not pinned down: the whole range fits equally well'
    if at_lo:
        return 'upper limit only'
    if at_hi:
        return 'lower limit only'
    return 'pinned'


def calibrate(problem: Problem, out: Path, *, mapper: Mapper,
              progress: Callable[[int, int, str], None] | None = None) -> Calibration:
    """Design, simulate, fit the surface, minimise, profile, confirm at the optimum.

    Parameters
    ----------
    problem : Problem
        Checked measurements and free parameters.
    out : Path
        The results folder (``OUT/cases/<key>.json``, resumable).
    mapper : Mapper
        :func:`dask_mapper` (the ``trc study`` path) or :func:`serial_mapper`.
    progress : callable, optional
        ``progress(done, total, what)``, e.g. :class:`~trc_monitor.cli.progress.Progress`.

    Returns
    -------
    Calibration
    """
    ps = problem.params
    u = design(len(ps))
    u0 = np.array([p.to_unit(p.default) for p in ps])
    u = np.vstack([u, u0])
    points = [tuple(p.from_unit(x) for p, x in zip(ps, row)) for row in u]
    points[-1] = tuple(p.default for p in ps)               # exactly the default
    res, ran = evaluate(problem, points, out, mapper=mapper, progress=progress)
    means = np.array([m for m, _ in res])
    stds = np.array([s for _, s in res])
    surf = fit_surface(u, means)
    cases = problem.cases()
    fitm = [m for m in problem.measurements if m.use == 'fit']
    idx = np.array([cases.index((m.segment_id, m.speed_kmh)) for m in problem.measurements])
    n = np.array([problem.seeds_of(s) for s, _ in cases])
    wz_sd = np.array([m.wz_sd for m in problem.measurements])
    use = np.array([m.use == 'fit' for m in problem.measurements])

    def sigma(weights: np.ndarray) -> np.ndarray:
        # the seed spread pooled over the design points with these weights
        spread = np.sqrt(weights @ stds ** 2 / np.sum(weights))
        return np.asarray(np.sqrt(spread[idx] ** 2 * (1 + 1 / n[idx]) + wz_sd ** 2))

    sig = sigma(np.ones(len(u)))
    if np.any(sig <= 0):
        bad = problem.measurements[int(np.flatnonzero(sig <= 0)[0])]
        raise InputError(f'{bad.source}: no spread to weigh it by (one seed, wz_sd 0): give '
                         '--seeds >= 2 or the measurement a wz_sd')
    mis = Misfit(surface=surf, case_index=idx[use], wz=np.array([m.wz for m in fitm]),
                 sigma=sig[use])
    fr = fit(mis, u)
    # the spread depends on the parameters (less damping, more scatter): weigh the design
    # points by their nearness to the optimum, as the polished surface does, and fit again
    sig = sigma(_local_weights(u, fr.u_best))
    mis = replace(mis, sigma=sig[use])
    fr = fit(mis, u)
    values = tuple(p.from_unit(x) for p, x in zip(ps, fr.u_best))
    # polish: run the model at the optimum, add it to the design, refit the surface weighted
    # towards the optimum, until the surface predicts the model there within POLISH_TOL sigma
    us, ms_, ran2, confirm = [*u], [*means], 0, res[-1]
    surf_at = surf.wz(fr.u_best)[0]
    for _ in range(POLISH_ROUNDS):
        got, k = evaluate(problem, [values], out, mapper=mapper, progress=progress)
        confirm, ran2 = got[0], ran2 + k
        points.append(values)
        if np.all(np.abs(surf_at[idx] - confirm[0][idx]) <= POLISH_TOL * sig):
            break
        us.append(fr.u_best)
        ms_.append(confirm[0])
        uu = np.array(us)
        surf = fit_surface(uu, np.array(ms_), weights=_local_weights(uu, fr.u_best))
        mis = replace(mis, surface=surf)
        fr = fit(mis, uu)
        values = tuple(p.from_unit(x) for p, x in zip(ps, fr.u_best))
        surf_at = surf.wz(fr.u_best)[0]
    else:                          # the last polished optimum has not been run yet
        got, k = evaluate(problem, [values], out, mapper=mapper, progress=progress)
        confirm, ran2 = got[0], ran2 + k
        points.append(values)
    w = np.array([m.wz for m in problem.measurements])

    def chi2(mean: np.ndarray) -> float:
        return float(np.sum(((mean[idx][use] - w[use]) / sig[use]) ** 2))

    return Calibration(
        problem=problem, fit=fr, values=values,
        ranges=tuple((p.from_unit(a), p.from_unit(b)) for p, (a, b) in zip(ps, fr.ranges)),
        ranges95=tuple((p.from_unit(a), p.from_unit(b)) for p, (a, b) in zip(ps, fr.ranges95)),
        pinned=tuple(_pinned(a, b) for a, b in fr.ranges),
        default=res[-1], fitted=confirm, surface_at_fit=surf_at,
        surface_rms_log=surf.rms_log, sigma=sig, chi2_default=chi2(res[-1][0]),
        chi2_fitted=chi2(confirm[0]),
        traverses=sum(len(problem.jobs(p)) for p in dict.fromkeys(points)),
        traverses_run=ran + ran2)


def report(cal: Calibration) -> dict[str, Any]:
    """The calibration as plain data (JSON): values, ranges, residuals per segment and speed."""
    pr = cal.problem
    cases = pr.cases()
    rows = []
    for m, s in zip(pr.measurements, cal.sigma):
        i = cases.index((m.segment_id, m.speed_kmh))
        rows.append({'segment_id': m.segment_id, 'speed_kmh': m.speed_kmh, 'use': m.use,
                     'measured_wz': m.wz, 'sigma': float(s),
                     'default_wz': float(cal.default[0][i]),
                     'fitted_wz': float(cal.fitted[0][i]),
                     'fitted_wz_std': float(cal.fitted[1][i]),
                     'surface_wz': float(cal.surface_at_fit[i]),
                     'residual_default': float(cal.default[0][i] - m.wz),
                     'residual_fitted': float(cal.fitted[0][i] - m.wz), 'source': m.source})
    n_fit = sum(m.use == 'fit' for m in pr.measurements)
    return {
        'calibration_version': CALIBRATION_VERSION, 'model_version': MODEL_VERSION,
        'line': pr.line.name, 'vehicle': pr.vehicle.name,
        'track': pr.track.name if pr.track is not None else None, 'seeds': pr.seeds,
        'fitted_measurements': n_fit, 'free_parameters': len(pr.params),
        'underdetermined': len(pr.params) > n_fit,
        'parameters': [{'name': p.name, 'kind': p.kind, 'lo': p.lo, 'hi': p.hi,
                        'default': p.default, 'fitted': v, 'range': list(r),
                        'range95': list(r95), 'status': st}
                       for p, v, r, r95, st in zip(pr.params, cal.values, cal.ranges,
                                                   cal.ranges95, cal.pinned)],
        'chi2_default': cal.chi2_default, 'chi2_fitted': cal.chi2_fitted,
        'chi2_surface': cal.fit.chi2_min,
        'surface_rms_log': [float(x) for x in cal.surface_rms_log],
        'residuals': rows, 'traverses': cal.traverses, 'traverses_run': cal.traverses_run}
