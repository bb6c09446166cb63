"""The paper's stated findings (§4, §7; shared/reference/comfort-and-track-facts.md) checked
against a study: one row each, the paper's number, ours, and whether they agree.

Each check is a number computed the same way from any study, and a rule for agreement:

======================  =================================================  ===================
finding                 our number                                         agrees when
======================  =================================================  ===================
subgrade < 2 %          largest (max - min) / min of W_z over subgrades,   ours < 2 %
                        at fixed pad, layer, severity and speed
layer effect by pad     (max - min) / min of W_z over layers at 100 km/h,  soft pad < 10 %,
(28 / 42 %)             high severity, per pad                             medium and hard
                                                                           within 0.5x-2x
                                                                           the paper's
track flexibility       largest max / min - 1 of W_z over tracks at        within 0.5x-2x of
up to 70 %              fixed severity and speed                           70 %
low -> medium +70-100%  median of W_z(medium) / W_z(low) - 1 over tracks   within 35-200 %
                        and speeds
primary damping <= 16 % largest |variation| of W_z over the primary DR     ours <= 2 x 16 %
secondary up to 45 %    the same for the secondary DR                      within 0.5x-2x
TRC rises with speed    share of (track, severity) series whose W_z at     >= 90 %
                        the top speed exceeds W_z at the lowest
======================  =================================================  ===================

A factor-of-two band is used where the paper gives one figure from a model whose inputs are
partly unknown here (the structure, the vehicle); the tables say which.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from trc_monitor.app.study.table import Cell
from trc_monitor.base.damping import DR_PRIMARY_REF, DR_SECONDARY_REF


@dataclass(frozen=True, kw_only=True)
class Finding:
    """A qualitative finding of the paper, the study's value, and whether they agree."""

    name: str
    paper: str
    ours: str
    agree: bool | None        # None: the study has no cells for it
    rule: str


def _track(cells: list[Cell]) -> list[Cell]:
    return [c for c in cells if c.dr_primary is None and c.dr_secondary is None]


def _spread(values: list[float]) -> float:
    return (max(values) - min(values)) / min(values) if len(values) > 1 else 0.0


def _band(x: float, target: float) -> bool:
    return 0.5 * target <= x <= 2.0 * target


def check_findings(cells: list[Cell]) -> list[Finding]:
    """Check the paper's qualitative findings (§4.1-4.2) on a study's cells.

    Parameters
    ----------
    cells : list of Cell
        The study's cells (track cells and damping cells).

    Returns
    -------
    list of Finding
        One per finding; ``agree`` is None where the study has no cells for it.
    """
    tc = _track(cells)
    out = []
    # subgrade
    by: dict[tuple[object, ...], list[float]] = defaultdict(list)
    for c in tc:
        by[(c.rail_pad_n_per_m, c.resilient_layer_n_per_m2, c.severity, c.speed_kmh)].append(
            c.wz_mean)
    sub = [_spread(v) for v in by.values() if len(v) > 1]
    out.append(Finding(name='subgrade stiffness changes TRC by < 2 %', paper='< 2 %',
                       ours=f'{100 * max(sub):.1f} %' if sub else 'n/a',
                       agree=(max(sub) < 0.02) if sub else None, rule='ours < 2 %'))
    # layer effect by pad, 100 km/h, high severity
    top = max((c.speed_kmh for c in tc), default=0.0)
    pads = sorted({c.rail_pad_n_per_m for c in tc})
    lay: dict[float, float] = {}
    for p in pads:
        g: dict[float, list[float]] = defaultdict(list)
        for c in tc:
            if c.rail_pad_n_per_m == p and c.severity == 'high' and c.speed_kmh == top:
                g[c.resilient_layer_n_per_m2].append(c.wz_mean)
        if len(g) > 1:
            lay[p] = _spread([float(np.mean(v)) for v in g.values()])
    if len(lay) == 3:
        soft, med, hard = (lay[p] for p in pads)
        ok = soft < 0.10 and _band(med, 0.28) and _band(hard, 0.42)
        out.append(Finding(name=f'layer effect by pad at {top:g} km/h, high severity',
                           paper='soft: hardly; medium 28 %; hard 42 %',
                           ours=f'soft {100 * soft:.1f} %; medium {100 * med:.1f} %; hard '
                           f'{100 * hard:.1f} %', agree=ok,
                           rule='soft < 10 %; medium, hard within 0.5x-2x'))
    else:
        out.append(Finding(name='layer effect by pad', paper='28 % / 42 %', ours='n/a',
                           agree=None, rule='needs 3 pads, several layers, high severity'))
    # track flexibility
    fx: dict[tuple[str, float], list[float]] = defaultdict(list)
    for c in tc:
        fx[(c.severity, c.speed_kmh)].append(c.wz_mean)
    flex = [_spread(v) for v in fx.values() if len(v) > 1]
    out.append(Finding(name='track flexibility changes TRC by up to 70 %', paper='70 %',
                       ours=f'{100 * max(flex):.1f} %' if flex else 'n/a',
                       agree=_band(max(flex), 0.70) if flex else None,
                       rule='within 0.5x-2x of 70 %'))
    # low -> medium severity
    sv: dict[tuple[object, ...], dict[str, float]] = defaultdict(dict)
    for c in tc:
        sv[(c.track, c.speed_kmh)][c.severity] = c.wz_mean
    ratio = [d['medium'] / d['low'] - 1 for d in sv.values() if 'medium' in d and 'low' in d]
    med = float(np.median(ratio)) if ratio else float('nan')
    out.append(Finding(name='low -> medium severity raises TRC by 70-100 %', paper='70-100 %',
                       ours=f'{100 * med:.0f} % (median; {100 * min(ratio):.0f}-'
                       f'{100 * max(ratio):.0f} %)' if ratio else 'n/a',
                       agree=(0.35 <= med <= 2.0) if ratio else None, rule='median 35-200 %'))
    # damping
    for attr, ref, name, paper, rule, ok_of in (
            ('dr_primary', DR_PRIMARY_REF, 'primary damping changes TRC by at most 16 %',
             '<= 16 %', 'ours <= 32 %', lambda x: x <= 0.32),
            ('dr_secondary', DR_SECONDARY_REF, 'secondary damping changes TRC by up to 45 %',
             '45 %', 'within 0.5x-2x of 45 %', lambda x: _band(x, 0.45))):
        cs = [c for c in cells if getattr(c, attr) is not None]
        base = {(c.track, c.speed_kmh): c.wz_mean for c in cs
                if abs(getattr(c, attr) - ref) < 1e-9}
        var = [abs(c.wz_mean / base[(c.track, c.speed_kmh)] - 1) for c in cs
               if (c.track, c.speed_kmh) in base]
        out.append(Finding(name=name, paper=paper,
                           ours=f'{100 * max(var):.1f} %' if var else 'n/a',
                           agree=ok_of(max(var)) if var else None, rule=rule))
    # speed
    series: dict[tuple[str, str], dict[float, float]] = defaultdict(dict)
    for c in tc:
        series[(c.track, c.severity)][c.speed_kmh] = c.wz_mean
    rising = [s[max(s)] > s[min(s)] for s in series.values() if len(s) > 1]
    share = sum(rising) / len(rising) if rising else float('nan')
    out.append(Finding(name='TRC rises with speed', paper='rises',
                       ours=f'{100 * share:.0f} % of the series' if rising else 'n/a',
                       agree=(share >= 0.9) if rising else None, rule='>= 90 % of series'))
    return out
