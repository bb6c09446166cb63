"""``trc fleet-report``: the network's comfort picture from a fleet dataset (HTML + PNG).

For each line it draws a heat map of W_z over chainage and date, the trend of every flagged
segment, and the ratio distribution per vehicle. It lists the vehicle factors and the ranked
segments (:mod:`trc_monitor.app.fleet.trends`). With ``evaluation`` (the ``--json`` of
``benchmarks/bench_baseline_eval.py``) it adds a bar chart of the alert references compared on
held-out traverses: false alarms per 1000 healthy traverses and traverses to the first alert.
"""
from __future__ import annotations

import html
from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from trc_monitor.app.figures import pyplot
from trc_monitor.app.fleet.trends import (
    DAY_NS,
    Effects,
    SegmentTrend,
    Traverses,
    fit_effects,
    load_traverses,
    segment_trends,
    traverse_table,
)
from trc_monitor.base.validate import safe_name


def _plt() -> Any:
    return pyplot()


def _day(t_ns: np.ndarray) -> np.ndarray:
    return np.floor(t_ns / DAY_NS).astype(np.int64)


def heatmap(tr: Traverses, line: str, path: Path) -> Path:
    """Draw measured / predicted W_z by day and chainage for one line into ``path`` (PNG)."""
    plt = _plt()
    days = _day(tr.t_ns)
    ud, uc = np.unique(days), np.unique(tr.chainage_m)
    grid = np.full((ud.size, uc.size), np.nan)
    for i, d in enumerate(ud):
        for j, c in enumerate(uc):
            m = (days == d) & (tr.chainage_m == c)
            if m.any():
                grid[i, j] = tr.wz[m].mean()
    fig, ax = plt.subplots(figsize=(10, 0.5 * ud.size + 2.5), dpi=100)
    im = ax.imshow(grid, aspect='auto', origin='lower', cmap='viridis',
                   extent=(uc.min() - 20, uc.max() + 20, -0.5, ud.size - 0.5))
    ax.set_yticks(range(ud.size),
                  [datetime.fromtimestamp(d * 86400, tz=UTC).strftime('%Y-%m-%d') for d in ud])
    ax.set_xlabel('chainage [m]')
    ax.set_title(f'{line}: measured W_z per segment and day (mean over traverses)')
    fig.colorbar(im, ax=ax, label='Sperling W_z [-]')
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def trend_plot(tr: Traverses, eff: Effects, trends: list[SegmentTrend], line: str,
               path: Path) -> Path:
    """Draw the adjusted ratio over time of the flagged segments (or the first) into ``path``."""
    plt = _plt()
    flagged = [t for t in trends if t.flagged] or trends[:1]
    fig, ax = plt.subplots(figsize=(8, 4), dpi=100)
    for t in flagged:
        m = tr.segment == t.segment
        x = tr.t_ns[m] / DAY_NS
        y = tr.ratio[m] / np.exp([eff.vehicle[v] for v in tr.vehicle[m]])
        ax.plot(x - x.min(), y, 'o', ms=4,
                label=f'{t.segment}: {t.slope_pct_per_day:+.2f} %/day'
                + (' (flagged)' if t.flagged else ''))
    ax.set_xlabel('days since the first traverse')
    ax.set_ylabel('measured / predicted W_z, vehicle removed [-]')
    ax.set_title(f'{line}: trend of the flagged segments')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def vehicle_plot(tr: Traverses, line: str, path: Path) -> Path:
    """Draw the measured / predicted W_z per vehicle (box plots) into ``path`` (PNG)."""
    plt = _plt()
    vehs = sorted(set(tr.vehicle.tolist()))
    fig, ax = plt.subplots(figsize=(max(4, 1.2 * len(vehs) + 2), 4), dpi=100)
    ax.boxplot([tr.ratio[tr.vehicle == v] for v in vehs], tick_labels=vehs)
    ax.set_ylabel('measured / predicted W_z [-]')
    ax.set_title(f'{line}: distribution per vehicle')
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def evaluation_plot(doc: dict[str, Any], path: Path) -> Path:
    """Bars per alert reference: false alarms / 1000 healthy traverses, traverses to the first
    alert of the worn and the stepped segment (a missing bar: no alert in the traverses seen)."""
    plt = _plt()
    res = doc['results']
    names = list(res)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), dpi=100)
    x = np.arange(len(names))
    axes[0].bar(x, [res[n]['false_alarms_per_1000'] for n in names], color='tab:red')
    axes[0].set_ylabel('false alarms / 1000 healthy traverses')
    for k, (key, label) in enumerate((('worn_first_alert', 'degrading'),
                                      ('step_first_alert', 'step'))):
        axes[1].bar(x + (k - 0.5) * 0.4, [res[n][key] or 0 for n in names], width=0.4,
                    label=label)
    axes[1].set_ylabel('traverses to the first alert (0: none)')
    axes[1].legend()
    for ax in axes:
        ax.set_xticks(x, names)
        ax.grid(alpha=0.3, axis='y')
    fig.suptitle('alert references on held-out traverses')
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _table(head: list[str], rows: list[list[Any]]) -> str:
    out = ['<table><tr>' + ''.join(f'<th>{html.escape(h)}</th>' for h in head) + '</tr>']
    for r in rows:
        out.append('<tr>' + ''.join(f'<td>{html.escape(str(x))}</td>' for x in r) + '</tr>')
    return '\n'.join(out) + '</table>'


def fleet_report(dataset: Path, out_html: Path, *, line: str | None = None,
                 alpha: float = 0.05, min_rise: float = 0.02,
                 evaluation: dict[str, Any] | None = None) -> dict[str, Any]:
    """Write the report and its figures beside ``out_html``; returns the per-line results."""
    lines = [line] if line else sorted(set(
        traverse_table(dataset, ['line'])['line'].to_pylist()))
    for ln in lines:            # a line name becomes part of the figure file names
        safe_name('line', ln)
    out_html.parent.mkdir(parents=True, exist_ok=True)
    parts = ['<!doctype html><meta charset="utf-8"><title>trc fleet report</title>',
             '<style>body{font-family:sans-serif;max-width:1100px;margin:auto}'
             'table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px}'
             'img{max-width:100%}</style>', f'<h1>Fleet report: {html.escape(str(dataset))}</h1>',
             f'<p>Degradation rule: Mann-Kendall one-sided p &lt; {alpha:g} / segments, '
             f'Theil-Sen slope &gt; 0, rise over the span &ge; {100 * min_rise:g} % '
             '(trc_monitor/app/fleet/trends.py).</p>']
    result: dict[str, Any] = {}
    stem = out_html.with_suffix('')
    for ln in lines:
        tr = load_traverses(dataset, line=ln)
        eff = fit_effects(tr)
        trends = segment_trends(tr, eff, alpha=alpha, min_rise=min_rise)
        imgs = [heatmap(tr, ln, Path(f'{stem}_{ln}_heatmap.png')),
                trend_plot(tr, eff, trends, ln, Path(f'{stem}_{ln}_trends.png')),
                vehicle_plot(tr, ln, Path(f'{stem}_{ln}_vehicles.png'))]
        result[ln] = {'traverses': int(tr.wz.size),
                      'vehicles': {v: float(np.exp(c)) for v, c in eff.vehicle.items()},
                      'segments': [asdict(t) for t in trends],
                      'flagged': [t.segment for t in trends if t.flagged],
                      'figures': [p.name for p in imgs]}
        parts.append(f'<h2>{html.escape(ln)} ({tr.wz.size} traverses)</h2>')
        parts.append('<h3>Segments ranked for maintenance</h3>' + _table(
            ['segment', 'chainage m', 'traverses', 'level', 'latest', 'slope %/day',
             'rise %', 'p', 'flagged'],
            [[t.segment, f'{t.chainage_m:.0f}', t.n, f'{t.level:.3f}', f'{t.latest:.3f}',
              f'{t.slope_pct_per_day:+.2f}', f'{t.rise_pct:+.1f}', f'{t.p_value:.2g}',
              'YES' if t.flagged else ''] for t in trends]))
        parts.append('<h3>Vehicle factors on W_z (track effects removed)</h3>' + _table(
            ['vehicle', 'factor'], [[v, f'{f:.3f}'] for v, f in
                                    sorted(result[ln]['vehicles'].items())]))
        for p in imgs:
            parts.append(f'<img src="{html.escape(p.name)}">')
    if evaluation is not None:
        img = evaluation_plot(evaluation, Path(f'{stem}_baseline_evaluation.png'))
        parts.append('<h2>Alert references on held-out traverses</h2>'
                     '<p>benchmarks/bench_baseline_eval.py: a baseline fitted on the first days '
                     'against the paper model and a simulation table on the later days.</p>'
                     + _table(['reference', 'healthy traverses', 'false alarms / 1000',
                               'degrading: to first alert', 'step: to first alert'],
                              [[n, r['healthy'], f"{r['false_alarms_per_1000']:.0f}",
                                r['worn_first_alert'] or 'none',
                                r['step_first_alert'] or 'none']
                               for n, r in evaluation['results'].items()])
                     + f'<img src="{html.escape(img.name)}">')
    out_html.write_text('\n'.join(parts) + '\n', encoding='utf-8')
    return result
