"""``trc predict``: the paper's TC x VC prediction (eq. 14-21) for a line or for one case.

``--line NAME --vehicle NAME --speed-kmh V`` predicts every segment of a catalog line;
``--track NAME --vehicle NAME --speed-kmh V --severity low|medium|high`` one case. Every output
carries the extrapolation flags: a query outside the fitted range still gets a number, never
silently.
"""
from __future__ import annotations

import argparse
import json
from typing import Any

from trc_monitor.base.errors import InputError
from trc_monitor.base.limits import MAX_SPEED_KMH
from trc_monitor.base.severity import (
    SEVERITIES,
    severity_from_amplitude,
    severity_from_class,
)
from trc_monitor.catalog.lines import get_line
from trc_monitor.catalog.tracks import get_track
from trc_monitor.catalog.vehicles import get_vehicle
from trc_monitor.prediction.cases import Model, predict_case, predict_line
from trc_monitor.prediction.model import MODEL_VERSION, predict
from trc_monitor.prediction.report import prediction_record, segment_record


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``trc predict`` to the ``trc`` sub-command parsers ``sub``."""
    p = sub.add_parser('predict', help='predicted W_z from the paper model (eq. 14-21)',
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument('--line', help='a line of config/lines.yaml: predict every segment')
    where.add_argument('--track', help='a track of config/tracks.yaml: predict one case')
    p.add_argument('--vehicle', required=True, help='a vehicle of config/vehicles.yaml')
    p.add_argument('--speed-kmh', required=True, type=float, metavar='V',
                   help='running speed in km/h')
    sev = p.add_mutually_exclusive_group()
    sev.add_argument('--severity', choices=SEVERITIES, help='irregularity class (with --track)')
    sev.add_argument('--max-amplitude-mm', type=float, metavar='MM',
                     help='largest irregularity amplitude, classed by §4.1 (with --track)')
    p.add_argument('--model', default=None, metavar='REFIT.json',
                   help="a refitted model from trc study instead of the paper's")
    p.add_argument('--json', action='store_true', help='print JSON instead of a table')


def _model(args: argparse.Namespace) -> tuple[Model, str]:
    if args.model is None:
        return predict, MODEL_VERSION
    from trc_monitor.prediction.refit import load_refit
    m = load_refit(args.model)
    return m.predict, m.version


def _flag(rec: dict[str, Any]) -> str:
    return '  EXTRAPOLATED: ' + '; '.join(rec['extrapolation']) if rec['extrapolated'] else ''


def _case(args: argparse.Namespace) -> dict[str, Any]:
    if args.severity is None and args.max_amplitude_mm is None:
        raise InputError('--track needs --severity low|medium|high or --max-amplitude-mm')
    severity = (severity_from_class(args.severity) if args.severity is not None
                else severity_from_amplitude(args.max_amplitude_mm))
    model, version = _model(args)
    pred = predict_case(track=get_track(args.track), vehicle=get_vehicle(args.vehicle),
                        speed_kmh=args.speed_kmh, severity=severity, model=model)
    rec = {'track': args.track, 'vehicle': args.vehicle, **prediction_record(pred)}
    if args.model is not None:
        rec['sensitivities'] = []            # the exact derivatives are the paper model's
    return dict(rec, model_version=version)


def _line(args: argparse.Namespace) -> dict[str, Any]:
    if args.severity is not None or args.max_amplitude_mm is not None:
        raise InputError('--severity and --max-amplitude-mm go with --track; a line takes each '
                         "segment's severity from config/lines.yaml")
    line, vehicle = get_line(args.line), get_vehicle(args.vehicle)
    model, version = _model(args)
    segs = [segment_record(sp) for sp in predict_line(line=line, vehicle=vehicle,
                                                      speed_kmh=args.speed_kmh, model=model)]
    return {'line': line.name, 'vehicle': vehicle.name, 'speed_kmh': args.speed_kmh,
            'model_version': version,
            'vc_assumed': any(s['vc_assumed'] for s in segs),
            'extrapolated': any(s['extrapolated'] for s in segs), 'segments': segs}


def _print_table(out: dict[str, Any]) -> None:
    if 'segments' not in out:
        print(f'{out["track"]} / {out["vehicle"]} at {out["speed_kmh"]:g} km/h, '
              f'{out["severity"]} severity: W_z = {out["wz_predicted"]:.3f} '
              f'(TC {out["tc"]:.3f} x VC {out["vc"]:.4f}'
              f'{", VC assumed 1: damping unknown" if out["vc_assumed"] else ""}){_flag(out)}')
        for s in out['sensitivities']:
            print(f'  dW_z/d{s["parameter"]} = {s["dwz_dparameter"]:.4g} per {s["unit"]} '
                  f'(elasticity {s["elasticity"]:.3f})')
        return
    print(f'{out["line"]} / {out["vehicle"]} at {out["speed_kmh"]:g} km/h '
          f'({out["model_version"]})')
    if out['vc_assumed']:
        print('  VC = 1 assumed: the vehicle catalog gives no damping for this vehicle')
    print(f'  {"segment":<8} {"chainage m":>17} {"track":<16} {"severity":<8} {"W_z":>6}')
    for s in out['segments']:
        print(f'  {s["segment_id"]:<8} {s["chainage_start_m"]:>8.1f}-{s["chainage_end_m"]:<8.1f}'
              f' {s["track"]:<16} {s["severity"]:<8} {s["wz_predicted"]:>6.3f}{_flag(s)}')


def run(args: argparse.Namespace) -> int:
    """Run ``trc predict``; 0 on success (bad input raises TrcError: ``error: ...``, exit 2)."""
    if not 0 < args.speed_kmh < MAX_SPEED_KMH:         # NaN fails too
        raise InputError(f'--speed-kmh={args.speed_kmh!r} must be > 0 and below '
                         f'{MAX_SPEED_KMH:g} km/h')
    out = _line(args) if args.line is not None else _case(args)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        _print_table(out)
    return 0
