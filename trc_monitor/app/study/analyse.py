"""After a study: the cell table, the refit model file, the findings table, figures, report.

Everything goes into the study folder: ``cells.csv``, ``refit.json`` (a track study; the
prediction source :mod:`trc_monitor.prediction.refit` reads it), ``vehicle_fit.json`` (a
damping study), ``findings.md``, the PNG figures and ``report.html``.
"""
from __future__ import annotations

import html
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from trc_monitor.app.study.figures import (
    damping_figures,
    html_report,
    refit_figure,
    speed_figures,
    variation,
)
from trc_monitor.app.study.findings import Finding, check_findings
from trc_monitor.app.study.fit import (
    fit_vehicle_polynomial,
    published_paper_params,
    refit_track,
)
from trc_monitor.app.study.grid import StudyGrid
from trc_monitor.app.study.table import Cell, cells_csv
from trc_monitor.base.damping import DR_PRIMARY_REF, DR_SECONDARY_REF
from trc_monitor.prediction.model import FP_COEFFS, FS_COEFFS
from trc_monitor.prediction.refit import REFIT_FORMAT
from trc_monitor.simulation.model import MODEL_VERSION


def findings_markdown(rows: list[Finding]) -> str:
    """The findings as a Markdown table (finding, paper, ours, agree, rule)."""
    lines = ['| finding | paper | ours | agree | rule |', '| --- | --- | --- | --- | --- |']
    for f in rows:
        mark = 'n/a' if f.agree is None else ('agree' if f.agree else '**disagree**')
        lines.append(f'| {f.name} | {f.paper} | {f.ours} | {mark} | {f.rule} |')
    return '\n'.join(lines) + '\n'


def _table_html(head: list[str], rows: list[list[Any]]) -> str:
    out = ['<table><tr>' + ''.join(f'<th>{html.escape(h)}</th>' for h in head) + '</tr>']
    for r in rows:
        out.append('<tr>' + ''.join(f'<td>{html.escape(str(x))}</td>' for x in r) + '</tr>')
    return '\n'.join(out) + '</table>'


def analyse(grid: StudyGrid, cs: list[Cell], out: Path) -> dict[str, Any]:
    """Write the study's products; returns a summary (what was written, the chosen form)."""
    (out / 'cells.csv').write_text(cells_csv(cs), encoding='utf-8')
    summary: dict[str, Any] = {'cells': len(cs)}
    sections: list[tuple[str, str]] = []
    images = speed_figures(cs, out) + damping_figures(cs, out)
    track_cells = [c for c in cs if c.dr_primary is None and c.dr_secondary is None]
    if len({(c.rail_pad_n_per_m, c.resilient_layer_n_per_m2, c.severity, c.speed_kmh)
            for c in track_cells}) >= 10:
        refit = refit_track(cs)
        doc = {'format': REFIT_FORMAT, 'study': grid.name, 'interaction_model': MODEL_VERSION,
               'chosen': refit.chosen, 'ranges': refit.ranges,
               'fits': {k: asdict(v) for k, v in refit.fits.items()},
               'published_paper_params': published_paper_params()}
        (out / 'refit.json').write_text(json.dumps(doc, indent=1) + '\n', encoding='utf-8')
        images.append(refit_figure(cs, refit, out))
        summary['chosen_form'] = refit.chosen
        pub = published_paper_params()
        rows = [[k, f'{pub[k]:.5g}', f'{refit.fits["paper"].params[k]:.5g}'] for k in pub]
        sections.append(('Refit of eq. 16 (normalised; see trc_monitor/app/study/fit.py)',
                         _table_html(['coefficient', 'published', 'refitted'], rows)))
        sections.append(('Forms compared', _table_html(
            ['form', 'R²', 'RMSE', 'CV RMSE', 'n'],
            [[f.form + (' (chosen)' if f.form == refit.chosen else ''), f'{f.r2:.4f}',
              f'{f.rmse:.4f}', f'{f.cv_rmse:.4f}', f.n] for f in refit.fits.values()])))
    veh: dict[str, Any] = {}
    for attr, ref, paper, name in (('dr_primary', DR_PRIMARY_REF, FP_COEFFS, 'primary'),
                                   ('dr_secondary', DR_SECONDARY_REF, FS_COEFFS, 'secondary')):
        phi, f = variation([c for c in cs if getattr(c, attr) is not None], attr, ref)
        if phi.size > 6:
            coef = fit_vehicle_polynomial(phi, f)
            veh[name] = {'coefficients_highest_first': [float(x) for x in coef],
                         'published': list(paper),
                         'rmse_pct': float(np.sqrt(np.mean((np.polyval(coef, phi) - f) ** 2))),
                         'points': int(phi.size)}
    if veh:
        (out / 'vehicle_fit.json').write_text(json.dumps(veh, indent=1) + '\n',
                                              encoding='utf-8')
        sections.append(('Refit of eq. 17-18', _table_html(
            ['suspension', 'refitted (highest power first)', 'published', 'RMSE %'],
            [[k, ', '.join(f'{x:.3g}' for x in v['coefficients_highest_first']),
              ', '.join(f'{x:.3g}' for x in v['published']), f'{v["rmse_pct"]:.2f}']
             for k, v in veh.items()])))
    rows_f = check_findings(cs)
    (out / 'findings.md').write_text(findings_markdown(rows_f), encoding='utf-8')
    sections.insert(0, ("The paper's findings against this study", _table_html(
        ['finding', 'paper', 'ours', 'agree', 'rule'],
        [[f.name, f.paper, f.ours, 'n/a' if f.agree is None else
          ('agree' if f.agree else 'DISAGREE'), f.rule] for f in rows_f])))
    sections.insert(0, ('Study', f'<p>{html.escape(grid.description)}</p><p>interaction model '
                        f'{html.escape(MODEL_VERSION)}; {len(cs)} cells, {grid.seeds} '
                        'seed(s) per cell</p>'))
    html_report(f'trc study {grid.name}', sections, images, out)
    summary['figures'] = [p.name for p in images]
    summary['disagreements'] = [f.name for f in rows_f if f.agree is False]
    return summary
