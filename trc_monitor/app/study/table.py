"""A study's results per cell: the seeds of each (track, severity, damping, speed) together."""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

from trc_monitor.app.study.run import CaseResult

CELL_FIELDS = ('track', 'rail_pad_n_per_m', 'resilient_layer_n_per_m2', 'subgrade_n_per_m2',
               'rail_pad_level', 'resilient_layer_level', 'subgrade_level', 'severity',
               'dr_primary', 'dr_secondary', 'speed_kmh', 'wz_mean', 'wz_std', 'seeds')


@dataclass(frozen=True, kw_only=True)
class Cell:
    """One cell of a study: a track, severity, damping and speed, with the W_z of each seed."""

    track: str
    rail_pad_n_per_m: float
    resilient_layer_n_per_m2: float
    subgrade_n_per_m2: float
    levels: tuple[str, str, str]
    severity: str
    dr_primary: float | None
    dr_secondary: float | None
    speed_kmh: float
    wz: tuple[float, ...]

    @property
    def wz_mean(self) -> float:
        """The mean W_z over the seeds."""
        return sum(self.wz) / len(self.wz)

    @property
    def wz_std(self) -> float:
        """The sample standard deviation of W_z over the seeds (0 for one seed)."""
        n = len(self.wz)
        if n < 2:
            return 0.0
        m = self.wz_mean
        return math.sqrt(sum((x - m) ** 2 for x in self.wz) / (n - 1))


def cells(results: list[CaseResult]) -> list[Cell]:
    """Group results by everything but the seed, in the order they come."""
    groups: dict[tuple[str, str, float | None, float | None, float], list[CaseResult]] = {}
    for r in results:
        c = r.case
        key = (str(c['track']['label']), str(c['severity']), c['dr_primary'],
               c['dr_secondary'], float(c['speed_kmh']))
        groups.setdefault(key, []).append(r)
    out = []
    for (label, sev, dp, ds, v), rs in groups.items():
        t = rs[0].case['track']
        out.append(Cell(track=label, rail_pad_n_per_m=t['rail_pad_n_per_m'],
                        resilient_layer_n_per_m2=t['resilient_layer_n_per_m2'],
                        subgrade_n_per_m2=t['subgrade_n_per_m2'], levels=tuple(t['levels']),
                        severity=sev, dr_primary=dp, dr_secondary=ds, speed_kmh=v,
                        wz=tuple(r.wz for r in rs)))
    return out


def cells_csv(cs: list[Cell]) -> str:
    """The cells as CSV text, with the columns of ``CELL_FIELDS``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator='\n')
    w.writerow(CELL_FIELDS)
    for c in cs:
        w.writerow([c.track, c.rail_pad_n_per_m, c.resilient_layer_n_per_m2, c.subgrade_n_per_m2,
                    *c.levels, c.severity, '' if c.dr_primary is None else c.dr_primary,
                    '' if c.dr_secondary is None else c.dr_secondary, c.speed_kmh,
                    f'{c.wz_mean:.6f}', f'{c.wz_std:.6f}', len(c.wz)])
    return buf.getvalue()
