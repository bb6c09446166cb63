"""One use case: a line x speeds x seeds through the interaction model -> a prediction table.

``trc simulate`` and the ``interaction_sim`` node both call :func:`simulate_table`; the table
document is the one :func:`trc_monitor.prediction.table.table_from_rows` reads and
``comfort_monitor`` takes with ``prediction_source: table``.
"""
from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from trc_monitor.base.errors import TrcError
from trc_monitor.catalog.lines import Line
from trc_monitor.catalog.vehicles import Vehicle
from trc_monitor.prediction.table import FORMAT
from trc_monitor.simulation.model import (
    MODEL_VERSION,
    SegmentRun,
    SimConfig,
    load_sim_config,
    simulate_line,
)

Progress = Callable[[int, int, str], None]


class SimulationCancelled(TrcError):
    """The caller asked a running :func:`simulate_table` to stop (a node shutting down)."""


def simulate_table(*, line: Line, vehicle: Vehicle, speeds_kmh: list[float], seeds: int,
                   conf: SimConfig | None = None, progress: Progress | None = None,
                   probes_m: tuple[float, ...] = (),
                   histories: Callable[[SegmentRun], None] | None = None,
                   cancel: threading.Event | None = None) -> dict[str, Any]:
    """The prediction table of every segment of ``line`` at every speed, over ``seeds`` rails.

    Parameters
    ----------
    line, vehicle : Line, Vehicle
        What to simulate (``config/lines.yaml``, ``config/vehicles.yaml``).
    speeds_kmh : list of float
        The speeds [km/h]; every segment must last at least one W_z window at each.
    seeds : int
        Random FRA profiles per segment x speed (a measured rail is simulated once).
    conf : SimConfig, optional
        The model settings (default: ``config/simulation.yaml``).
    progress : callable, optional
        ``progress(done, total, what)`` before each run and once at the end.
    probes_m, histories :
        Passed to :func:`~trc_monitor.simulation.model.simulate_line` (time histories).
    cancel : threading.Event, optional
        When set, the simulation stops before its next run with :class:`SimulationCancelled`.

    Returns
    -------
    dict
        The table document: ``format``, ``source`` (``'simulation'``), ``model_version``,
        ``line``, ``vehicle`` and ``segments`` (one row per segment x speed: ``wz_mean``,
        ``wz_std``, ``seeds``, ``wz_runs``).

    Raises
    ------
    InputError
        Bad seeds or a segment too short for a window at a speed, before any work.
    SimulationCancelled
        ``cancel`` was set.
    """
    def step(done: int, total: int, what: str) -> None:
        if cancel is not None and cancel.is_set():
            raise SimulationCancelled(f'simulation stopped at {done}/{total} runs')
        if progress is not None:
            progress(done, total, what)

    rows = simulate_line(line=line, vehicle=vehicle, speeds_kmh=speeds_kmh, seeds=seeds,
                         conf=conf if conf is not None else load_sim_config(), progress=step,
                         probes_m=probes_m, histories=histories)
    return {'format': FORMAT, 'source': 'simulation', 'model_version': MODEL_VERSION,
            'line': line.name, 'vehicle': vehicle.name, 'segments': rows}
