"""The study's figures (PNG, matplotlib Agg) and an HTML page that gathers them.

- ``speed_<severity>.png``: the equivalents of Figures 11-14. TRC against speed, one panel per
  resilient layer, one line per rail pad. The line is the mean over seeds and subgrades, and
  the band is +- 1 standard deviation of the same values (the subgrade adds 0.4 % at most in
  the §4.1 study, so the band is the seeds' spread).
- ``damping.png``: Figures 15-17. TRC against the primary and the secondary damping ratio,
  one line per track and speed.
- ``variation.png``: Figure 18. The percentage variation of TRC against phi, with the fitted
  degree-6 polynomials and the paper's eq. 17-18.
- ``refit.png``: the refit's observed against predicted W_z, for each form.
"""
from __future__ import annotations

import html
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from trc_monitor.app.figures import pyplot
from trc_monitor.app.study.fit import Refit, track_data
from trc_monitor.app.study.table import Cell
from trc_monitor.base.damping import DR_PRIMARY_REF, DR_SECONDARY_REF, phi_pct
from trc_monitor.prediction.model import FP_COEFFS, FS_COEFFS
from trc_monitor.prediction.refit import LOGLIN_NAMES, PAPER_NAMES, predict_form


def _plt() -> Any:
    return pyplot()


def speed_figures(cells: list[Cell], out: Path) -> list[Path]:
    """Write ``speed_<severity>.png`` (Figures 11-14) into ``out``; return their paths."""
    plt = _plt()
    track = [c for c in cells if c.dr_primary is None and c.dr_secondary is None]
    paths = []
    for sev in ('high', 'medium', 'low'):
        cs = [c for c in track if c.severity == sev]
        if not cs:
            continue
        layers = sorted({c.levels[1] or f'{c.resilient_layer_n_per_m2:g}' for c in cs},
                        key=lambda n: min(c.resilient_layer_n_per_m2 for c in cs
                                          if (c.levels[1] or f'{c.resilient_layer_n_per_m2:g}')
                                          == n))
        fig, axes = plt.subplots(1, len(layers), figsize=(4 * len(layers), 3.6), dpi=100,
                                 sharey=True, squeeze=False)
        for ax, layer in zip(axes[0], layers):
            groups: dict[str, dict[float, list[Cell]]] = defaultdict(lambda: defaultdict(list))
            for c in cs:
                if (c.levels[1] or f'{c.resilient_layer_n_per_m2:g}') == layer:
                    groups[c.levels[0] or f'{c.rail_pad_n_per_m / 1e6:g} MN/m'][
                        c.speed_kmh].append(c)
            for pad, by_v in groups.items():
                v = np.array(sorted(by_v))
                wz = [np.concatenate([np.array(c.wz) for c in by_v[x]]) for x in v]
                m = np.array([w.mean() for w in wz])
                sd = np.array([w.std(ddof=1) if w.size > 1 else 0.0 for w in wz])
                ax.plot(v, m, marker='o', ms=3, label=f'pad {pad}')
                ax.fill_between(v, m - sd, m + sd, alpha=0.2)
            ax.set_title(f'resilient layer {layer}')
            ax.set_xlabel('speed [km/h]')
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel(f'Sperling W_z [-], {sev} severity')
        axes[0][-1].legend(fontsize=8)
        fig.tight_layout()
        p = out / f'speed_{sev}.png'
        fig.savefig(p)
        plt.close(fig)
        paths.append(p)
    return paths


def damping_figures(cells: list[Cell], out: Path) -> list[Path]:
    """Write ``damping.png`` (Figures 15-17) into ``out``; return the paths written."""
    plt = _plt()
    paths: list[Path] = []
    dp = [c for c in cells if c.dr_primary is not None]
    ds = [c for c in cells if c.dr_secondary is not None]
    if not dp and not ds:
        return paths
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), dpi=100)
    for ax, cs, attr, name in ((axes[0], dp, 'dr_primary', 'primary'),
                               (axes[1], ds, 'dr_secondary', 'secondary')):
        groups: dict[tuple[str, float], list[Cell]] = defaultdict(list)
        for c in cs:
            groups[(c.track, c.speed_kmh)].append(c)
        for (tr, v), g in sorted(groups.items()):
            g = sorted(g, key=lambda c: getattr(c, attr))
            ax.plot([getattr(c, attr) for c in g], [c.wz_mean for c in g], marker='o', ms=3,
                    label=f'{tr} {v:g} km/h')
        ax.set_xlabel(f'{name} damping ratio DR [-]')
        ax.set_ylabel('Sperling W_z [-]')
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    p = out / 'damping.png'
    fig.savefig(p)
    plt.close(fig)
    paths.append(p)
    # Figure 18: percentage variation against phi, with eq. 17-18 and a refitted polynomial
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), dpi=100)
    for ax, cs, attr, ref, paper, name in (
            (axes[0], dp, 'dr_primary', DR_PRIMARY_REF, FP_COEFFS, 'primary'),
            (axes[1], ds, 'dr_secondary', DR_SECONDARY_REF, FS_COEFFS, 'secondary')):
        phi, f = variation(cs, attr, ref)
        if phi.size:
            ax.plot(phi, f, '.', color='0.4', label='study (all tracks and speeds)')
            if phi.size > 6:
                x = np.linspace(-100, 100, 201)
                ax.plot(x, np.polyval(np.polyfit(phi, f, 6), x), label='refitted (degree 6)')
        x = np.linspace(-100, 100, 201)
        eq = 17 if name == 'primary' else 18
        ax.plot(x, np.polyval(paper, x), '--', label=f'paper eq. {eq}')
        ax.set_xlabel(f'phi_{name[0].upper()} = (DR / {ref:g} - 1) x 100 [%]')
        ax.set_ylabel('variation of W_z [%]')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    p = out / 'variation.png'
    fig.savefig(p)
    plt.close(fig)
    paths.append(p)
    return paths


def variation(cs: list[Cell], attr: str, ref: float) -> tuple[np.ndarray, np.ndarray]:
    """(phi %, F %) of every cell against the cell of the same track and speed at the
    reference damping ratio (the Figure 18 axes)."""
    base = {(c.track, c.speed_kmh): c.wz_mean for c in cs if abs(getattr(c, attr) - ref) < 1e-9}
    phi, f = [], []
    for c in cs:
        b = base.get((c.track, c.speed_kmh))
        if b:
            phi.append(phi_pct(getattr(c, attr), ref))
            f.append((c.wz_mean / b - 1) * 100)
    return np.array(phi), np.array(f)


def refit_figure(cells: list[Cell], refit: Refit, out: Path) -> Path:
    """Write ``refit.png``, observed against predicted W_z for each refit form; return its path."""
    plt = _plt()
    d = track_data(cells)
    fig, axes = plt.subplots(1, len(refit.fits), figsize=(5 * len(refit.fits), 4.2), dpi=100)
    for ax, (form, ff) in zip(np.atleast_1d(axes), refit.fits.items()):
        names = PAPER_NAMES if form == 'paper' else LOGLIN_NAMES
        pred = predict_form(form, np.array([ff.params[k] for k in names]), d)
        ax.plot(d.wz, pred, '.', ms=3)
        lo, hi = float(min(d.wz.min(), pred.min())), float(max(d.wz.max(), pred.max()))
        ax.plot([lo, hi], [lo, hi], 'k--', lw=0.8)
        ax.set_title(f'{form}: R² {ff.r2:.3f}, CV RMSE {ff.cv_rmse:.3f}'
                     + (' (chosen)' if form == refit.chosen else ''))
        ax.set_xlabel('W_z of the interaction model [-]')
        ax.set_ylabel('W_z of the fitted form [-]')
        ax.grid(alpha=0.3)
    fig.tight_layout()
    p = out / 'refit.png'
    fig.savefig(p)
    plt.close(fig)
    return p


def html_report(title: str, sections: list[tuple[str, str]], images: list[Path],
                out: Path) -> Path:
    """One page: text sections (already HTML-safe tables or escaped text) and the figures."""
    parts = [f'<!doctype html><meta charset="utf-8"><title>{html.escape(title)}</title>',
             '<style>body{font-family:sans-serif;max-width:1100px;margin:auto}'
             'table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px}'
             'img{max-width:100%}</style>', f'<h1>{html.escape(title)}</h1>']
    for head, body in sections:
        parts += [f'<h2>{html.escape(head)}</h2>', body]
    for img in images:
        parts.append(f'<h3>{html.escape(img.stem)}</h3><img src="{html.escape(img.name)}">')
    p = out / 'report.html'
    p.write_text('\n'.join(parts) + '\n', encoding='utf-8')
    return p
