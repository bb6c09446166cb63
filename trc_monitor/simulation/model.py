"""The interaction model fed from the catalogs: one segment, or every segment of a line.

Each segment is simulated on its own: the vehicle starts in static equilibrium ``settle_m``
before the segment (where the irregularity is ramped in), and the segment's W_z is the Sperling
index (paper eq. 7, the comfort core's ``sperling_wz``) of the carbody acceleration while the
carbody centre is inside it. Profiles are generated per (seed, severity) over the whole line, so
neighbouring segments see one continuous realisation.
"""
from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from trc_monitor.base.errors import CatalogError, InputError
from trc_monitor.base.resources import config_path
from trc_monitor.base.units import kmh_to_mps
from trc_monitor.base.validate import choice
from trc_monitor.catalog.fields import Fields, catalog_root
from trc_monitor.catalog.lines import Line, Segment
from trc_monitor.catalog.tracks import TrackSystem
from trc_monitor.catalog.vehicles import Vehicle
from trc_monitor.comfort.sperling import MIN_WINDOW_S, sperling_wz
from trc_monitor.simulation.irregularity import (
    Profile,
    extend_profile,
    random_profile,
    read_profile,
)
from trc_monitor.simulation.ring import simulate_ring
from trc_monitor.simulation.solver import SimResult, SimSettings, hertz_constant, simulate
from trc_monitor.simulation.track import TrackModel
from trc_monitor.simulation.vehicle import SideVehicle

MODEL_VERSION = ('trc-interaction/2 (3 EB beams on a ring, 10-DOF, Hertz, Newmark, '
                 'FRA Fryba one-sided)')
_ESTIMATE_KEYS = ('carbody_pitch_inertia_kg_m2', 'bogie_pitch_inertia_kg_m2', 'wheelset_mass_kg',
                  'bogie_half_spacing_m', 'wheelbase_half_m', 'primary_damping_n_s_per_m',
                  'secondary_damping_n_s_per_m', 'reasons')
_SETTING_KEYS = ('dt_s', 'elements_per_spacing', 'settle_m', 'ramp_m', 'margin_m', 'sponge_m',
                 'wheel_radius_m', 'ring_gap_m')
SOLVERS = ('ring', 'reference')


@dataclass(frozen=True, kw_only=True)
class SimConfig:
    """The simulation settings of ``config/simulation.yaml`` and its per-vehicle estimates."""

    settings: dict[str, float]
    estimates: dict[str, dict[str, Any]]


def load_sim_config(path: Path | None = None) -> SimConfig:
    """Read and validate ``config/simulation.yaml`` (or ``path``).

    Returns
    -------
    SimConfig
        ``settings`` (step, FE mesh, settling, ramp, margins, sponges, wheel radius, ring gap) and
        the estimates of vehicle values the catalog lacks, with their reasons.
    """
    p = path if path is not None else config_path('simulation.yaml')
    entries, top = catalog_root(p, 'vehicles', extra=('settings',), schema_name='simulation')
    st = Fields(top.raw('settings'), path=p, where='settings', allowed=_SETTING_KEYS)
    settings = {k: st.number(k) for k in _SETTING_KEYS}
    est: dict[str, dict[str, Any]] = {}
    for name, e in entries.items():
        f = Fields(e, path=p, where=f'vehicles.{name}', allowed=_ESTIMATE_KEYS)
        est[name] = {k: f.number(k) for k in _ESTIMATE_KEYS[:-1] if f.has(k)}
        est[name]['reasons'] = f.texts('reasons')
    return SimConfig(settings=settings, estimates=est)


def side_vehicle(v: Vehicle, conf: SimConfig) -> SideVehicle:
    """One side of a catalog vehicle; values the catalog lacks come from the estimates."""
    est = conf.estimates.get(v.name, {})

    def pick(name: str, value: float | None) -> float:
        out = value if value is not None else est.get(name)
        if out is None:
            raise CatalogError(f'vehicle {v.name!r}: {name} is neither in vehicles.yaml nor '
                               'estimated in simulation.yaml')
        return float(out)

    return SideVehicle(
        carbody_mass_kg=v.carbody_mass_kg / 2,
        carbody_pitch_inertia_kg_m2=pick('carbody_pitch_inertia_kg_m2',
                                         v.carbody_pitch_inertia_kg_m2) / 2,
        bogie_mass_kg=v.bogie_mass_kg / 2,
        bogie_pitch_inertia_kg_m2=pick('bogie_pitch_inertia_kg_m2',
                                       v.bogie_pitch_inertia_kg_m2) / 2,
        wheel_mass_kg=pick('wheelset_mass_kg', v.wheelset_mass_kg) / 2,
        primary_stiffness_n_per_m=v.primary.stiffness_n_per_m,
        primary_damping_n_s_per_m=pick('primary_damping_n_s_per_m', v.primary.damping_n_s_per_m),
        secondary_stiffness_n_per_m=v.secondary.stiffness_n_per_m,
        secondary_damping_n_s_per_m=pick('secondary_damping_n_s_per_m',
                                         v.secondary.damping_n_s_per_m),
        bogie_half_spacing_m=pick('bogie_half_spacing_m', v.bogie_half_spacing_m),
        wheelbase_half_m=pick('wheelbase_half_m', v.wheelbase_half_m))


def track_model(t: TrackSystem, conf: SimConfig) -> TrackModel:
    """The per-rail FE track of a catalog track system (needs its ``structure``)."""
    s = t.structure
    if s is None:
        raise CatalogError(f'track {t.name!r} has no structure in tracks.yaml: the full model '
                           'needs its beams and layers (only the prediction model can use it)')
    return TrackModel(
        rail_ei_n_m2=s.rail.flexural_rigidity_n_m2, rail_mass_kg_per_m=s.rail.mass_kg_per_m,
        pad_stiffness_n_per_m=t.rail_pad_stiffness_n_per_m,
        pad_damping_n_s_per_m=s.rail_pad_damping_n_s_per_m, pad_spacing_m=s.fastening_spacing_m,
        slab_ei_n_m2=s.slab.flexural_rigidity_n_m2, slab_mass_kg_per_m=s.slab.mass_kg_per_m,
        layer_stiffness_n_per_m2=t.resilient_layer_stiffness_n_per_m2,
        layer_damping_n_s_per_m2=s.resilient_layer.damping_n_s_per_m2,
        base_ei_n_m2=s.base.flexural_rigidity_n_m2, base_mass_kg_per_m=s.base.mass_kg_per_m,
        subgrade_stiffness_n_per_m2=s.subgrade.stiffness_n_per_m2,
        subgrade_damping_n_s_per_m2=s.subgrade.damping_n_s_per_m2,
        elements_per_spacing=int(conf.settings['elements_per_spacing']))


def sim_settings(conf: SimConfig, speed_mps: float, **over: float) -> SimSettings:
    """The solver settings of a run at ``speed_mps``, ``over`` replacing some of ``conf``.

    Parameters
    ----------
    conf : SimConfig
        The simulation settings.
    speed_mps : float
        Constant speed [m/s].
    **over : float
        Settings to replace, by their names in ``simulation.yaml``.

    Returns
    -------
    SimSettings
    """
    st = dict(conf.settings)
    st.update(over)
    return SimSettings(speed_mps=speed_mps, dt_s=st['dt_s'], settle_m=st['settle_m'],
                       ramp_m=st['ramp_m'], margin_m=st['margin_m'], sponge_m=st['sponge_m'],
                       hertz_n_per_m15=hertz_constant(st['wheel_radius_m']))


def run_setup(vehicle: Vehicle, speed_kmh: float, conf: SimConfig
              ) -> tuple[SimSettings, SideVehicle]:
    """The settings and the one-side vehicle of a run at ``speed_kmh`` (which must be > 0)."""
    v = kmh_to_mps(speed_kmh)
    if not (math.isfinite(v) and v > 0):
        raise InputError(f'{speed_kmh=!r} must be > 0')
    return sim_settings(conf, v), side_vehicle(vehicle, conf)


def profile_length_m(length_m: float, st: SimSettings, sv: SideVehicle) -> float:
    """The rail a run over ``length_m`` needs: the settling run-in, the run itself, the leading
    wheel's lead over the carbody centre, and 1 m to spare."""
    return length_m + st.settle_m + float(sv.wheel_offsets_m.max()) + 1.0


def profile_seed(key: str, severity: str, seed: int) -> int:
    """The random seed of the rail profile ``(key, severity, seed)``: 64 bits of SHA-256.

    Parameters
    ----------
    key : str
        Names the family of rails: a line's name, or ``'study/<name>'`` for a study.
    severity : str
        The severity class of the profile.
    seed : int
        The realisation within the family.

    Returns
    -------
    int
        A seed for :func:`~trc_monitor.simulation.irregularity.random_profile`; the same
        arguments give the same rail on every machine.
    """
    h = hashlib.sha256(f'{key}/{severity}/{seed}'.encode()).digest()
    return int.from_bytes(h[:8], 'little')


#: Makes the rail of a run once its settings and vehicle are known.
ProfileMaker = Callable[[SimSettings, SideVehicle], Profile]


def random_rail(*, key: str, severity: str, seed: int, length_m: float) -> ProfileMaker:
    """The random rail of ``(key, severity, seed)`` long enough for a run over ``length_m``.

    Parameters
    ----------
    key, severity, seed
        As for :func:`profile_seed`.
    length_m : float
        The length the run covers after settling [m]; the rail adds the run-in and the
        vehicle's length (:func:`profile_length_m`).

    Returns
    -------
    ProfileMaker
        Profile x = 0 is the start of the run (the carbody centre ``settle_m`` before the
        measured stretch).
    """
    def make(st: SimSettings, sv: SideVehicle) -> Profile:
        return random_profile(length_m=profile_length_m(length_m, st, sv), severity=severity,
                              seed=profile_seed(key, severity, seed))
    return make


@dataclass(frozen=True, kw_only=True)
class Traverse:
    """What one run of :func:`run_traverse` gives: the histories and how they were made."""

    result: SimResult
    settings: SimSettings
    profile: Profile            # in run chainage (x = 0 where the run starts)
    wz: float | None            # W_z of the carbody over the run; None when not measured


def run_traverse(*, track: TrackSystem, vehicle: Vehicle, speed_kmh: float, length_m: float,
                 conf: SimConfig, profile: ProfileMaker, solver: str = 'ring',
                 probes_m: tuple[float, ...] = (), measure: bool = True,
                 context: str = '') -> Traverse:
    """The one run sequence of the interaction model: settings, rail, solver, W_z.

    Every simulation of the package (a segment, a whole line, a study case) runs through here:
    the settings and one-side vehicle at ``speed_kmh`` (:func:`run_setup`), the rail from
    ``profile``, the track model of ``track``, the solver over ``length_m`` after the settling
    run, and the Sperling W_z (paper eq. 7) of the carbody acceleration.

    Parameters
    ----------
    track : TrackSystem
        The track system (it needs its ``structure``).
    vehicle : Vehicle
        The catalog vehicle; missing values come from the estimates of ``conf``.
    speed_kmh : float
        Constant speed, > 0 [km/h].
    length_m : float
        The stretch measured after the settling run [m].
    conf : SimConfig
        The simulation settings.
    profile : ProfileMaker
        Makes the rail in run chainage, e.g. :func:`random_rail`.
    solver : {'ring', 'reference'}
        The fast ring solver or the plain reference solver on a fixed track.
    probes_m : tuple of float
        Run chainages where the rail and slab displacements are recorded.
    measure : bool
        Compute W_z (False for runs kept only for their histories).
    context : str
        Prefixed to an error of the W_z computation (e.g. the run is too short).

    Returns
    -------
    Traverse
    """
    choice('solver', solver, SOLVERS)
    st, sv = run_setup(vehicle, speed_kmh, conf)
    prof = profile(st, sv)
    model = track_model(track, conf)
    if solver == 'ring':
        res = simulate_ring(track=model, vehicle=sv, profile=prof, length_m=length_m,
                            settings=st, ring_gap_m=conf.settings['ring_gap_m'],
                            probes_m=probes_m)
    else:
        res = simulate(track=model, vehicle=sv, profile=prof, length_m=length_m, settings=st,
                       probes_m=probes_m)
    wz = None
    if measure:
        try:
            wz = float(sperling_wz(res.carbody_acc_mps2, st.output_rate_hz))
        except InputError as err:
            if not context:
                raise
            raise InputError(f'{context}: {err}') from err
    return Traverse(result=res, settings=st, profile=prof, wz=wz)


@dataclass(frozen=True, kw_only=True)
class SegmentRun:
    """One traverse of one segment at one speed and seed: its W_z and, when kept, its histories."""

    segment_id: str
    speed_kmh: float
    seed: int
    wz: float
    profile_scale: float
    contact_loss_steps: int
    result: SimResult | None = None           # the histories (run chainage; see start_m)
    start_m: float = 0.0                      # line chainage of run chainage 0


def simulate_segment(*, segment: Segment, line: Line, vehicle: Vehicle, speed_kmh: float,
                     seed: int, conf: SimConfig, profile: Profile | None = None,
                     solver: str = 'ring', probes_m: tuple[float, ...] = (),
                     keep: bool = False) -> SegmentRun:
    """W_z of one traverse of ``segment`` by ``vehicle`` at ``speed_kmh`` (one seed).

    ``solver`` is ``'ring'`` (the fast solver, :mod:`trc_monitor.simulation.ring`) or
    ``'reference'`` (the plain solver on a fixed full-length track). ``probes_m`` are line
    chainages where rail and slab displacements are recorded; ``keep`` returns the histories
    in ``SegmentRun.result`` (their chainages are run chainages: add ``SegmentRun.start_m``).
    """
    choice('solver', solver, SOLVERS)
    seg_len = segment.end_m - segment.start_m
    settle_m = conf.settings['settle_m']
    start = segment.start_m - settle_m                       # run chainage 0
    given = profile
    whole_line = random_rail(key=line.name, severity=segment.severity.name, seed=seed,
                             length_m=line.end_m - line.start_m)

    def rail(st: SimSettings, sv: SideVehicle) -> Profile:
        line_prof = given
        if line_prof is None:           # the line's rail: profile x = 0 is line.start_m - settle
            full = whole_line(st, sv)
            x0 = line.start_m - st.settle_m
            line_prof = Profile(x_m=full.x_m + x0, r_m=full.r_m, scale=full.scale,
                                source=full.source)
        local = Profile(x_m=line_prof.x_m - start, r_m=line_prof.r_m, scale=line_prof.scale,
                        source=line_prof.source)
        if local.x_m[0] > 0:
            raise InputError(f'the profile starts at {line_prof.x_m[0]:g} m; segment '
                             f'{segment.segment_id} needs it from {start:g} m')
        return local

    tr = run_traverse(track=segment.track, vehicle=vehicle, speed_kmh=speed_kmh,
                      length_m=seg_len, conf=conf, profile=rail, solver=solver,
                      probes_m=tuple(x - start for x in probes_m),
                      context=f'segment {segment.segment_id} ({seg_len:g} m) at '
                      f'{speed_kmh:g} km/h')
    assert tr.wz is not None
    return SegmentRun(segment_id=segment.segment_id, speed_kmh=speed_kmh, seed=seed, wz=tr.wz,
                      profile_scale=tr.profile.scale,
                      contact_loss_steps=tr.result.contact_losses,
                      result=tr.result if keep else None, start_m=start)


def measured_profile(segment: Segment, vehicle: Vehicle, conf: SimConfig) -> Profile:
    """The segment's measured profile, made to cover its run (see ``extend_profile``)."""
    path = segment.profile_path
    assert path is not None
    prof = read_profile(path)
    if prof.x_m[0] > segment.start_m or prof.x_m[-1] < segment.end_m:
        raise InputError(f'{path}: the profile covers {prof.x_m[0]:g}-{prof.x_m[-1]:g} m; '
                         f'segment {segment.segment_id} is {segment.start_m:g}-'
                         f'{segment.end_m:g} m')
    span = float(side_vehicle(vehicle, conf).wheel_offsets_m.max())
    return extend_profile(prof, start_m=segment.start_m - conf.settings['settle_m'] - 1.0,
                          end_m=segment.end_m + span + 1.0)


def simulate_line(*, line: Line, vehicle: Vehicle, speeds_kmh: list[float], seeds: int,
                  conf: SimConfig, progress: Callable[[int, int, str], None] | None = None,
                  probes_m: tuple[float, ...] = (),
                  histories: Callable[[SegmentRun], None] | None = None
                  ) -> list[dict[str, Any]]:
    """Rows of a prediction table: every segment x speed, W_z mean and spread over seeds.

    ``histories``, when given, receives every run with its time histories (and the rail and
    slab at those of ``probes_m`` that lie in or near the segment).
    """
    if seeds < 1:
        raise InputError(f'{seeds=} must be >= 1')
    jobs = [(seg, v) for v in speeds_kmh for seg in line.segments]
    for seg, v in jobs:                          # fail before any work, not after hours
        dur = (seg.end_m - seg.start_m) / kmh_to_mps(v)
        if dur < MIN_WINDOW_S:
            raise InputError(f'segment {seg.segment_id} ({seg.end_m - seg.start_m:g} m) at '
                             f'{v:g} km/h lasts {dur:.2f} s; W_z needs >= {MIN_WINDOW_S:g} s')
    measured = {seg.segment_id: measured_profile(seg, vehicle, conf) for seg in line.segments
                if seg.profile_path is not None}
    total = sum(1 if seg.segment_id in measured else seeds for seg, _ in jobs)
    done = 0
    rows = []
    for seg, v in jobs:
        wz = []
        prof = measured.get(seg.segment_id)
        for k in range(1 if prof is not None else seeds):   # a measured rail is one rail
            if progress is not None:
                progress(done, total, f'{seg.segment_id} {v:g} km/h seed {k}')
            near = tuple(x for x in probes_m
                         if seg.start_m - conf.settings['settle_m'] <= x <= seg.end_m + 10.0)
            run = simulate_segment(segment=seg, line=line, vehicle=vehicle, speed_kmh=v, seed=k,
                                   conf=conf, profile=prof, probes_m=near,
                                   keep=histories is not None)
            if histories is not None:
                histories(run)
            wz.append(run.wz)
            done += 1
        row: dict[str, Any] = {'segment_id': seg.segment_id, 'speed_kmh': v,
                               'wz_mean': float(np.mean(wz)),
                               'wz_std': float(np.std(wz, ddof=1)) if len(wz) > 1 else 0.0,
                               'seeds': len(wz), 'wz_runs': wz}
        if prof is not None:
            row['profile'] = prof.source
        rows.append(row)
    if progress is not None:
        progress(total, total, 'done')
    return rows


@dataclass(frozen=True, kw_only=True)
class LineRun:
    """One continuous run over a whole line: the histories, and where the run started."""

    result: SimResult
    start_chainage_m: float          # line chainage of result.chainage_m == 0
    speed_kmh: float
    seed: int


def simulate_run(*, line: Line, vehicle: Vehicle, speed_kmh: float, seed: int,
                 conf: SimConfig) -> LineRun:
    """The vehicle over the whole line in one run (for synthetic recordings).

    The rails are the realisation :func:`simulate_segment` uses for the same ``(line, seed)``,
    so a recording and the per-segment predictions see the same track. One run has one track
    model and one profile, so every segment must have the same track system and severity
    class; a line that mixes them is refused with the first segment that differs.
    """
    first = line.segments[0]
    for s in line.segments[1:]:
        if s.track.name != first.track.name or s.severity.name != first.severity.name:
            raise InputError(f'segment {s.segment_id} of {line.name} has track '
                             f'{s.track.name}/{s.severity.name}, not {first.track.name}/'
                             f'{first.severity.name}: one run needs one track and severity')
    length = line.end_m - line.start_m
    # the same realisation as simulate_segment: profile x = 0 is line.start_m - settle_m
    tr = run_traverse(track=first.track, vehicle=vehicle, speed_kmh=speed_kmh, length_m=length,
                      conf=conf, profile=random_rail(key=line.name, severity=first.severity.name,
                                                     seed=seed, length_m=length),
                      measure=False)
    return LineRun(result=tr.result, start_chainage_m=line.start_m - tr.settings.settle_m,
                   speed_kmh=speed_kmh, seed=seed)
