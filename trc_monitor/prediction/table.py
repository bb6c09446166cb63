"""Prediction tables: segment x speed -> W_z, written offline (``trc simulate``) and read here.

The file is JSON, so scripts and the fleet tools can read it without this package::

    {"format": "trc_monitor/prediction-table/1", "source": "simulation",
     "model_version": "...", "line": "isfahan_line1", "vehicle": "isfahan_metro",
     "segments": [{"segment_id": "S01", "speed_kmh": 30.0, "wz_mean": 0.91, "wz_std": 0.02,
                   "seeds": 4}, ...]}

Between tabulated speeds the W_z is interpolated linearly; outside them the nearest value is used
and the look-up is flagged as extrapolated.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from trc_monitor.base.enums import PredictionSource
from trc_monitor.base.errors import CatalogError
from trc_monitor.base.resources import JSON_MAX_BYTES, read_bounded_text
from trc_monitor.base.units import kmh_to_mps

FORMAT = 'trc_monitor/prediction-table/1'
#: What a table may name as its source: the labels of PAPER_MODEL, TABLE and SIMULATION.
SOURCES = tuple(s.label for s in PredictionSource if s not in (PredictionSource.NONE,
                                                             PredictionSource.REFIT,
                                                             PredictionSource.BASELINE))


@dataclass(frozen=True, kw_only=True)
class SpeedCurve:
    """W_z of one segment at increasing speeds (m/s)."""

    speed_mps: tuple[float, ...]
    wz_mean: tuple[float, ...]
    wz_std: tuple[float, ...]
    seeds: tuple[int, ...]

    def __post_init__(self) -> None:
        n = len(self.speed_mps)
        if not n or {len(self.wz_mean), len(self.wz_std), len(self.seeds)} != {n}:
            raise CatalogError(f'a speed curve needs equal, non-empty columns (speeds {n}, '
                               f'wz_mean {len(self.wz_mean)}, wz_std {len(self.wz_std)}, '
                               f'seeds {len(self.seeds)})')
        if any(b <= a for a, b in zip(self.speed_mps, self.speed_mps[1:])):
            raise CatalogError(f'speed_mps={self.speed_mps!r} must increase')
        for name, col in (('speed_mps', self.speed_mps), ('wz_mean', self.wz_mean),
                          ('wz_std', self.wz_std)):
            bad = [v for v in col if not (math.isfinite(v) and v >= 0)]
            if bad:
                raise CatalogError(f'{name} holds {bad[0]!r}; values must be finite and >= 0')

    def at(self, speed_mps: float) -> tuple[float, bool]:
        """(W_z, extrapolated) at ``speed_mps``."""
        lo, hi = self.speed_mps[0], self.speed_mps[-1]
        out = not (lo <= speed_mps <= hi)
        return float(np.interp(speed_mps, self.speed_mps, self.wz_mean)), out


@dataclass(frozen=True, kw_only=True)
class PredictionTable:
    """A validated prediction table: where it came from and one speed curve per segment id."""

    source: str
    model_version: str
    line: str
    vehicle: str
    curves: dict[str, SpeedCurve]


def read_prediction_table(path: str | Path) -> PredictionTable:
    """Read and validate a prediction table file; errors name the file and the row."""
    p = Path(path)
    try:
        data = json.loads(read_bounded_text(p, JSON_MAX_BYTES))
    except OSError as err:
        raise CatalogError(f'{p}: cannot read the prediction table: {err}') from err
    except json.JSONDecodeError as err:
        raise CatalogError(f'{p}: not JSON: {err}') from err
    return table_from_rows(data, where=str(p))


def table_from_rows(data: Any, *, where: str = 'prediction table') -> PredictionTable:
    """Validate a prediction table already in memory (the JSON document as Python objects)."""
    p = where
    if not isinstance(data, dict) or data.get('format') != FORMAT:
        raise CatalogError(f'{p}: format must be {FORMAT!r}')
    source = data.get('source')
    if source not in SOURCES:
        raise CatalogError(f'{p}: source={source!r} must be one of {", ".join(SOURCES)}')
    rows: dict[str, list[tuple[float, float, float, int]]] = {}
    segments = data.get('segments')
    if not isinstance(segments, list) or not segments:
        raise CatalogError(f'{p}: segments must be a non-empty list')
    for i, r in enumerate(segments):
        try:
            seg = str(r['segment_id'])
            row = (kmh_to_mps(float(r['speed_kmh'])), float(r['wz_mean']),
                   float(r.get('wz_std', 0.0)), int(r.get('seeds', 1)))
        except (KeyError, TypeError, ValueError) as err:
            raise CatalogError(f'{p}: segments[{i}]: {err!r}; each row needs segment_id, '
                               'speed_kmh and wz_mean') from err
        rows.setdefault(seg, []).append(row)
    curves = {}
    for seg, rs in rows.items():
        rs.sort()
        try:
            curves[seg] = SpeedCurve(speed_mps=tuple(r[0] for r in rs),
                                     wz_mean=tuple(r[1] for r in rs),
                                     wz_std=tuple(r[2] for r in rs),
                                     seeds=tuple(r[3] for r in rs))
        except CatalogError as err:
            raise CatalogError(f'{p}: segment {seg!r}: {err}') from err
    return PredictionTable(source=source, model_version=str(data.get('model_version', '')),
                           line=str(data.get('line', '')), vehicle=str(data.get('vehicle', '')),
                           curves=curves)
