"""``trc wz FILE``: Sperling W_z (paper eq. 7) of a CSV acceleration record, whole and rolling.

``--standard`` adds the time-filtered indices of each gap-free piece of the grid
(:func:`trc_monitor.comfort.record_indices.record_indices`): ``sperling`` the B(f)-filtered W_z
per 5 s block and its interval total, ``en12299`` C_c per 5 s block (Wb vertical, Wd lateral;
N_MV needs three axes, which a one-column CSV does not give), ``iso2631`` the ISO 2631-1 a_w,
MTVV, VDV, crest factor and the basic-method flag; ``all`` the three.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any, TextIO

import numpy as np

from trc_monitor.base.enums import Direction
from trc_monitor.base.errors import InputError
from trc_monitor.base.limits import WZ_FS_HZ, WZ_MAX_GRID_SAMPLES, WZ_WINDOW_S
from trc_monitor.base.resources import comfort_defaults
from trc_monitor.base.validate import within
from trc_monitor.comfort.en12299 import BLOCK_S
from trc_monitor.comfort.record_indices import record_indices
from trc_monitor.comfort.resample import GridChunk, GridSettings, grid_time_ns, resample_uniform
from trc_monitor.comfort.rolling import WindowSettings, rolling_comfort_grid
from trc_monitor.comfort.sperling import MIN_FS_HZ, check_rate_and_length, sperling_wz
from trc_monitor.comfort.sperling_time import wz_interval_total
from trc_monitor.storage.csv_accel import read_accel_csv

NS = 1e9
STANDARDS = ('sperling', 'en12299', 'iso2631', 'all')


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``trc wz`` to the ``trc`` sub-command parsers ``sub``."""
    p = sub.add_parser('wz', help='Sperling W_z of a CSV record (time s, acceleration m/s^2)',
                       description=__doc__)
    p.add_argument('file', help='CSV with a header; time in s, acceleration in m/s^2')
    p.add_argument('--fs', type=float, default=None, metavar='HZ',
                   help='grid rate in Hz (default: from the median sample interval; >= 60)')
    p.add_argument('--axis', choices=('vertical', 'lateral'), default='vertical',
                   help="Sperling's B(f) curve (default vertical)")
    p.add_argument('--window-s', type=float, default=None, metavar='S',
                   help='rolling window in s (default: config/comfort.yaml, 5 s)')
    p.add_argument('--hop-s', type=float, default=None, metavar='S',
                   help='hop between windows in s (default: config/comfort.yaml, 1 s)')
    p.add_argument('--time-col', default=None, help='time column name (default: first)')
    p.add_argument('--accel-col', default=None, help='acceleration column (default: second)')
    p.add_argument('--standard', choices=STANDARDS, default=None,
                   help='add the time-filtered indices of one standard (or all) per gap-free '
                        'piece: sperling (B(f)-filtered W_z), en12299 (C_c per 5 s), iso2631 '
                        '(a_w, MTVV, VDV, crest factor, basic-method flag)')
    p.add_argument('--json', action='store_true', help='print JSON instead of a table')


def _round_fs(fs: float) -> float:
    """A rate read off jittered stamps: the nearest whole Hz when within 0.1 % of it."""
    whole = float(round(fs))
    return whole if whole > 0 and abs(fs - whole) <= 1e-3 * whole else fs


def check_args(args: argparse.Namespace) -> None:
    """The bounds of ``--fs``, ``--window-s`` and ``--hop-s``, before the file is read."""
    if args.fs is not None:
        within('--fs', args.fs, *WZ_FS_HZ, ' Hz')
    if args.window_s is not None:
        within('--window-s', args.window_s, *WZ_WINDOW_S, ' s')
    if args.hop_s is not None:
        fs = args.fs if args.fs is not None else WZ_FS_HZ[1]
        within('--hop-s', args.hop_s, 1.0 / fs, WZ_WINDOW_S[1], ' s (one grid step to the '
               'longest window)')


def run(args: argparse.Namespace) -> int:
    """Run ``trc wz``; 0 on success (bad input raises TrcError: ``error: ...``, exit 2)."""
    check_args(args)
    rec = read_accel_csv(args.file, time_column=args.time_col, accel_column=args.accel_col)
    if rec.t_ns.size < 2:
        raise InputError(f'{rec.path}: {rec.t_ns.size} samples; need a record of at least 2 s')
    fs = args.fs if args.fs is not None else _round_fs(rec.median_rate_hz())
    if not math.isfinite(fs) or fs < MIN_FS_HZ:
        raise InputError(f'{rec.path}: fs={fs:g} Hz must be >= {MIN_FS_HZ:g} Hz '
                         '(the Sperling band reaches 30 Hz)')
    within('fs', fs, *WZ_FS_HZ, ' Hz')
    conf = comfort_defaults()
    for key in ('window_s', 'hop_s'):
        if getattr(args, key) is not None:
            conf[key] = getattr(args, key)
    # the grid spans the record except holes longer than restart_gap_s (they restart it)
    steps_s = np.diff(rec.t_ns) / NS
    covered_s = float(steps_s[steps_s <= conf['restart_gap_s']].sum())
    if covered_s * fs > WZ_MAX_GRID_SAMPLES:
        raise InputError(f'{rec.path}: {covered_s:g} s at fs={fs:g} Hz is '
                         f'{covered_s * fs:.3g} grid samples; the limit is '
                         f'{WZ_MAX_GRID_SAMPLES:.3g}')
    if conf['hop_s'] * fs < 1.0:
        raise InputError(f'--hop-s {conf["hop_s"]!r} s is shorter than one grid step '
                         f'(1/fs = {1 / fs:g} s)')
    settings = WindowSettings(grid=GridSettings(fs_hz=fs, max_gap_s=conf['max_gap_s'],
                                                restart_gap_s=conf['restart_gap_s'],
                                                reorder_s=conf['reorder_s']),
                              direction=args.axis, window_s=conf['window_s'], hop_s=conf['hop_s'])
    pieces = resample_uniform(rec.t_ns, rec.accel_mps2, settings.grid)
    n_grid = sum(c.values.size for c in pieces)
    check_rate_and_length(fs, n_grid, min_window_s=settings.window_s)
    series = rolling_comfort_grid(pieces, settings)
    has_gap = len(pieces) > 1 or any(bool(c.gap.any()) for c in pieces)
    overall = None if has_gap else float(sperling_wz(pieces[0].values, fs, direction=args.axis))
    t0 = int(rec.t_ns[0])
    windows = [{'t_start_s': (w.t_start_ns - t0) / NS, 't_end_s': (w.t_end_ns - t0) / NS,
                'wz': w.wz, 'valid': w.valid, 'reason': w.reason, 'cc_mps2': w.cc_mps2,
                'iso_aw_mps2': w.iso_aw_mps2} for w in series.records()]
    report = {
        'file': str(rec.path), 'axis': args.axis, 'fs_hz': fs, 'samples': int(rec.t_ns.size),
        'duration_s': (int(rec.t_ns[-1]) - t0) / NS, 'index': 'sperling_rms_eq7',
        'wz': overall, 'wz_reason': 'gap' if has_gap else '',
        'window_s': settings.window_s, 'hop_s': settings.hop_s,
        'valid_windows': int(np.count_nonzero(series.valid)), 'windows': windows,
    }
    if args.standard is not None:
        report['standard'] = args.standard
        report['standards'] = [_piece_standards(c, fs, args.axis, args.standard, t0)
                               for c in pieces]
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        sys.stdout.write('\n')
        return 0
    out = sys.stdout
    out.write(f"{report['file']}: {report['samples']} samples, {report['duration_s']:.2f} s, "
              f"grid {fs:g} Hz, axis {args.axis}\n")
    if overall is None:
        out.write('W_z (whole record): not computed - the record has a gap; see the windows\n')
    else:
        out.write(f'W_z (whole record, RMS form of eq. 7): {overall:.3f}\n')
    out.write(f'\n{"t_start_s":>10} {"t_end_s":>9} {"W_z":>6} {"C_c m/s2":>9} '
              f'{"a_w m/s2":>9}  valid\n')
    for w in windows:
        if w['valid']:
            out.write(f"{w['t_start_s']:10.2f} {w['t_end_s']:9.2f} {w['wz']:6.3f} "
                      f"{w['cc_mps2']:9.4f} {w['iso_aw_mps2']:9.4f}  yes\n")
        else:
            out.write(f"{w['t_start_s']:10.2f} {w['t_end_s']:9.2f} {'-':>6} {'-':>9} "
                      f"{'-':>9}  no ({w['reason']})\n")
    for piece in report.get('standards', []):
        _write_piece(out, piece)
    return 0


def _piece_standards(chunk: GridChunk, fs: float, axis: Direction, standard: str,
                     t0_ns: int) -> dict[str, object]:
    """The time-filtered indices of one gap-free grid piece (a JSON object)."""
    t_start_s = (grid_time_ns(chunk.origin_ns, chunk.k0, NS / fs) - t0_ns) / NS
    n = chunk.values.size
    out: dict[str, object] = {'t_start_s': t_start_s, 'duration_s': n / fs, 'samples': n,
                              'filled_samples': int(np.count_nonzero(chunk.gap))}
    n_block = int(round(BLOCK_S * fs))
    if n < max(n_block, int(round(fs))) or abs(n_block - BLOCK_S * fs) > 1e-6 * n_block:
        out['reason'] = (f'{n / fs:.3g} s at {fs:g} Hz: the standards need at least one whole '
                         f'{BLOCK_S:g} s block of whole samples')
        return out
    ind = record_indices(chunk.values, fs, direction=axis)
    blocks = [t_start_s + BLOCK_S * k for k in range(ind.cc_mps2.size)]
    if standard in ('sperling', 'all'):
        out['sperling_time'] = {
            'index': 'eq. 7 on the B(f)-filtered signal per 5 s block',
            'blocks': [{'t_start_s': t, 'wz': float(w)} for t, w in zip(blocks, ind.wz_time)],
            'interval_total': wz_interval_total(ind.wz_time)}
    if standard in ('en12299', 'all'):
        out['en12299'] = {
            'curve': 'Wb' if axis == 'vertical' else 'Wd',
            'index': 'C_cz' if axis == 'vertical' else 'C_cy',
            'blocks': [{'t_start_s': t, 'cc_mps2': float(c)} for t, c in zip(blocks, ind.cc_mps2)],
            'nmv': None, 'nmv_reason': 'N_MV needs the x, y and z floor axes; the CSV has one'}
    if standard in ('iso2631', 'all'):
        r = ind.iso
        out['iso2631'] = {
            'curve': r.curve, 'aw_mps2': r.aw_mps2, 'peak_mps2': r.peak_mps2,
            'crest_factor': r.crest_factor, 'mtvv_mps2': r.mtvv_mps2,
            'vdv_mps175': r.vdv_mps175, 'mtvv_ratio': r.mtvv_ratio, 'vdv_ratio': r.vdv_ratio,
            'basic_method_sufficient': r.basic_method_sufficient, 'reasons': list(r.reasons)}
    return out


def _write_piece(out: TextIO, piece: dict[str, Any]) -> None:
    out.write(f"\npiece at {piece['t_start_s']:.2f} s, {piece['duration_s']:.2f} s:")
    if 'reason' in piece:
        out.write(f" no standards ({piece['reason']})\n")
        return
    out.write('\n')
    if 'sperling_time' in piece:
        st = piece['sperling_time']
        wz = ' '.join(f"{b['wz']:.3f}" for b in st['blocks'])
        out.write(f"  W_z time-filtered per 5 s: {wz}\n"
                  f"  W_z interval total (sum rule over blocks): {st['interval_total']:.3f}\n")
    if 'en12299' in piece:
        en = piece['en12299']
        cc = ' '.join(f"{b['cc_mps2']:.4f}" for b in en['blocks'])
        out.write(f"  EN 12299 {en['index']} ({en['curve']}) per 5 s, m/s2: {cc}\n")
    if 'iso2631' in piece:
        r = piece['iso2631']
        flag = 'yes' if r['basic_method_sufficient'] else 'no (' + ', '.join(r['reasons']) + ')'
        out.write(f"  ISO 2631-1 ({r['curve']}): a_w {r['aw_mps2']:.4f} m/s2, MTVV "
                  f"{r['mtvv_mps2']:.4f} m/s2, VDV {r['vdv_mps175']:.4f} m/s1.75, crest "
                  f"{r['crest_factor']:.2f}; basic method sufficient: {flag}\n")
