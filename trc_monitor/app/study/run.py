"""Running a study: one case on the interaction model, persisted results, Dask execution.

:func:`run_case` is a plain function of a case (so any Dask worker can run it). Results go to
``OUT/cases/<key>.json``, one file per case, written atomically (a temporary file renamed into
place), so an interrupted study loses at most the cases in flight and a re-run computes only
what is missing. The driver writes the files; workers only compute.
"""
from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from trc_monitor.app.cluster import WORKER_WAIT_S, dask_results, worker_wait
from trc_monitor.app.study.grid import StudyCase, StudyGrid
from trc_monitor.base.damping import damping_from_ratio
from trc_monitor.base.errors import InputError, TrcError
from trc_monitor.catalog.tracks import get_track
from trc_monitor.catalog.vehicles import Vehicle, get_vehicle
from trc_monitor.simulation.model import (
    MODEL_VERSION,
    SimConfig,
    load_sim_config,
    random_rail,
    run_traverse,
)


@dataclass(frozen=True, kw_only=True)
class CaseResult:
    """One finished case: its key, W_z, contact-loss steps, wall time and the case itself."""

    key: str
    wz: float
    contact_loss_steps: int
    wall_s: float
    case: dict[str, Any]


def with_damping(v: Vehicle, *, dr_primary: float | None, dr_secondary: float | None
                 ) -> Vehicle:
    """The vehicle with damping set from damping ratios, C = DR sqrt(K m) (paper eq. 12-13)."""
    out = v
    if dr_primary is not None:
        c = damping_from_ratio(damping_ratio=dr_primary,
                               stiffness_n_per_m=v.primary.stiffness_n_per_m,
                               mass_kg=v.bogie_mass_kg)
        out = replace(out, primary=replace(out.primary, damping_n_s_per_m=c))
    if dr_secondary is not None:
        c = damping_from_ratio(damping_ratio=dr_secondary,
                               stiffness_n_per_m=v.secondary.stiffness_n_per_m,
                               mass_kg=v.carbody_mass_kg)
        out = replace(out, secondary=replace(out.secondary, damping_n_s_per_m=c))
    return out


def run_case(case: StudyCase, conf: SimConfig | None = None) -> CaseResult:
    """W_z of one case: ``length_m`` of the varied track at ``speed_kmh`` (ring solver)."""
    conf = conf if conf is not None else load_sim_config()
    t0 = time.perf_counter()
    base = get_track(case.structure_track)
    s = base.structure
    if s is None:
        raise InputError(f'structure_track {case.structure_track!r} has no structure')
    tr = case.track
    track = replace(base, rail_pad_stiffness_n_per_m=tr.rail_pad_n_per_m,
                    resilient_layer_stiffness_n_per_m2=tr.resilient_layer_n_per_m2,
                    subgrade_stiffness_n_per_m2=tr.subgrade_n_per_m2,
                    structure=replace(s, subgrade=replace(
                        s.subgrade, stiffness_n_per_m2=tr.subgrade_n_per_m2)))
    vehicle = with_damping(get_vehicle(case.vehicle), dr_primary=case.dr_primary,
                           dr_secondary=case.dr_secondary)
    # the same rail for every track, speed and damping of one (severity, seed): differences
    # between cells are then the track's and the vehicle's, not the profile's
    rail = random_rail(key=f'study/{case.study}', severity=case.severity, seed=case.seed,
                       length_m=case.length_m)
    try:
        run = run_traverse(track=track, vehicle=vehicle, speed_kmh=case.speed_kmh,
                           length_m=case.length_m, conf=conf, profile=rail)
    except TrcError as err:
        raise InputError(f'case {case.track.label} {case.severity} {case.speed_kmh:g} km/h '
                         f'seed {case.seed}: {err}') from err
    assert run.wz is not None
    return CaseResult(key=case.key(MODEL_VERSION, conf.settings), wz=run.wz,
                      contact_loss_steps=run.result.contact_losses,
                      wall_s=time.perf_counter() - t0, case=asdict(case))


class ResultStore:
    """``OUT/cases/<key>.json``: one finished case each, never half-written."""

    def __init__(self, out: Path) -> None:
        self.dir = out / 'cases'
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise InputError(f'--out {str(out)!r}: cannot create: {err}') from err

    def has(self, key: str) -> bool:
        """True when the case ``key`` is finished and stored."""
        return (self.dir / f'{key}.json').is_file()

    def put(self, r: CaseResult) -> None:
        """Store one result atomically (a temporary file renamed into place)."""
        final = self.dir / f'{r.key}.json'
        tmp = final.with_suffix(f'.tmp{os.getpid()}')
        tmp.write_text(json.dumps(asdict(r), sort_keys=True) + '\n', encoding='utf-8')
        os.replace(tmp, final)

    def get(self, key: str) -> CaseResult:
        """The stored result of the case ``key``."""
        data = json.loads((self.dir / f'{key}.json').read_text(encoding='utf-8'))
        return CaseResult(**data)


def run_study(grid: StudyGrid, out: Path, *, scheduler: str | None = None,
              workers: int | None = None, max_cases: int | None = None,
              worker_wait_s: float = WORKER_WAIT_S,
              progress: Callable[[int, int, str], None] | None = None
              ) -> tuple[list[CaseResult], int]:
    """Run the cases not yet in ``out`` on Dask; (all results in case order, cases run now).

    ``scheduler`` is the address of an existing Dask scheduler; without it a local cluster of
    ``workers`` processes (default: the machine's cores) is started and closed; on a scheduler
    a first worker is waited for at most ``worker_wait_s``. ``max_cases`` stops after that
    many new cases (what an interruption leaves; tests use it).
    """
    worker_wait(worker_wait_s)
    conf = load_sim_config()
    store = ResultStore(out)
    cases = grid.cases()
    keys = [c.key(MODEL_VERSION, conf.settings) for c in cases]
    todo = [c for c, k in zip(cases, keys) if not store.has(k)]
    done, total = len(cases) - len(todo), len(cases)
    if max_cases is not None:
        todo = todo[:max_cases]
    ran = 0
    if todo:
        for r in dask_results(run_case, todo, scheduler=scheduler, workers=workers,
                              worker_wait_s=worker_wait_s):
            store.put(r)
            ran += 1
            if progress is not None:
                progress(done + ran, total, f'{r.case["track"]["label"]} '
                         f'{r.case["speed_kmh"]:g} km/h')
    results = [store.get(k) for k in keys if store.has(k)]
    return results, ran
