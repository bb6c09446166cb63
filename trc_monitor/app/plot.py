"""``trc replay --plot``: W_z along the chainage with the prediction band and the alerts.

The rolling windows are drawn at the chainage of their end; each complete traverse is a bar
across its segment; the prediction is a band from predicted x (1 - deviation_warn) to predicted x
(1 + deviation_warn), the range inside which no deviation alert is raised; raised alerts are
marked where they were raised. matplotlib's non-interactive Agg backend, so no display is needed.
"""
from __future__ import annotations

from pathlib import Path

from trc_monitor.app.figures import pyplot
from trc_monitor.app.replay import ReplayResult
from trc_monitor.base.errors import InputError


def plot_replay(res: ReplayResult, out: str | Path, *, deviation_warn: float,
                wz_warn: float) -> Path:
    """Draw a replay's W_z along the chainage (windows, traverses, predictions, alerts) as PNG.

    Raises
    ------
    InputError
        An output that does not end in ``.png`` or cannot be written.
    """
    plt = pyplot()
    path = Path(out)
    if path.suffix.lower() != '.png':
        raise InputError(f'--plot {str(path)!r} must end in .png')
    fig, ax = plt.subplots(figsize=(11, 4.8), dpi=110)
    try:
        pts = [(w.chainage_m, w.vertical.wz) for w in res.indices
               if w.chainage_m is not None and w.vertical.wz is not None]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], '.', ms=3, color='0.55',
                    label='rolling window (end chainage)')
        labelled = {'meas': False, 'pred': False}
        for s in res.segments:
            t, p = s.traverse, s.prediction
            a, b = s.chainage_start_m, s.chainage_end_m
            if p is not None:
                ax.fill_between([a, b], p.wz * (1 - deviation_warn), p.wz * (1 + deviation_warn),
                                color='tab:blue', alpha=0.18, lw=0,
                                label=None if labelled['pred'] else
                                f'prediction ±{100 * deviation_warn:.0f} %')
                ax.plot([a, b], [p.wz, p.wz], color='tab:blue', lw=1)
                labelled['pred'] = True
            if t.wz is not None and t.valid:
                ax.plot([t.entry_chainage_m, t.exit_chainage_m], [t.wz, t.wz],
                        color='tab:red' if t.complete else 'tab:orange', lw=2.5,
                        label=None if labelled['meas'] else 'measured per traverse')
                labelled['meas'] = True
        chain = {w.t_end_ns: w.chainage_m for w in res.indices}
        seg_mid = {s.traverse.segment_id: 0.5 * (s.chainage_start_m + s.chainage_end_m)
                   for s in res.segments}
        for k, al in enumerate(x for x in res.alerts if x.active):
            c = seg_mid.get(al.segment_id, chain.get(al.t_ns))
            if c is not None:
                ax.axvline(c, color='tab:red' if al.level >= 2 else 'tab:olive', ls='--',
                           lw=0.8, label=None if k else 'alert raised')
        ax.axhline(wz_warn, color='k', ls=':', lw=0.8, label=f'W_z warn limit {wz_warn:g}')
        ax.set_xlabel('chainage [m]')
        ax.set_ylabel('Sperling W_z, vertical [-]')
        ax.set_title(f'{res.line}: {res.bag.name}')
        ax.grid(alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
        fig.tight_layout()
        try:
            fig.savefig(path)
        except OSError as err:
            raise InputError(f'--plot {str(path)!r}: cannot write: {err}') from err
    finally:
        plt.close(fig)
    return path
