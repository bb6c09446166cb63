"""Where the shipped configuration lives, installed or in a checkout.

Looked up in order: ``$TRC_MONITOR_CONFIG`` (a folder), the checkout's ``config/`` beside the
package, then ``share/trc_monitor/config`` under the Python prefix and under every
``AMENT_PREFIX_PATH`` entry (where ``pip install .`` and colcon put ``data_files``).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import yaml

from trc_monitor.errors import CatalogError

PACKAGE = 'trc_monitor'


def config_dirs() -> list[Path]:
    """Candidate configuration folders, most specific first."""
    out = []
    env = os.environ.get('TRC_MONITOR_CONFIG')
    if env:
        out.append(Path(env))
    out.append(Path(__file__).resolve().parents[1] / 'config')
    prefixes = [sys.prefix] + [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(
        os.pathsep) if p]
    out += [Path(p) / 'share' / PACKAGE / 'config' for p in prefixes]
    return out


def config_path(name: str) -> Path:
    """The first existing ``name`` in :func:`config_dirs`."""
    for d in config_dirs():
        if (d / name).is_file():
            return d / name
    raise CatalogError(f'config file {name!r} not found in: '
                       + ', '.join(str(d) for d in config_dirs()))


def load_yaml(path: Path) -> Any:
    """Read one YAML file with the safe loader; errors name the file."""
    try:
        with path.open(encoding='utf-8') as fh:
            return yaml.safe_load(fh)
    except OSError as err:
        raise CatalogError(f'{path}: cannot read: {err}') from err
    except yaml.YAMLError as err:
        raise CatalogError(f'{path}: not valid YAML: {err}') from err


COMFORT_KEYS = ('window_s', 'hop_s', 'max_gap_s', 'restart_gap_s', 'reorder_s')


def comfort_defaults(path: Path | None = None) -> dict[str, float]:
    """The comfort core defaults of ``config/comfort.yaml``, validated as numbers."""
    p = path if path is not None else config_path('comfort.yaml')
    data = load_yaml(p)
    if not isinstance(data, dict):
        raise CatalogError(f'{p}: expected a mapping of settings, got {type(data).__name__}')
    unknown = sorted(set(data) - set(COMFORT_KEYS))
    if unknown:
        raise CatalogError(f'{p}: unknown key {unknown[0]!r}; known: {", ".join(COMFORT_KEYS)}')
    out = {}
    for k, v in data.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise CatalogError(f'{p}: key {k!r}: {v!r} is not a number')
        out[k] = float(v)
    missing = [k for k in COMFORT_KEYS if k not in data]
    if missing:
        raise CatalogError(f'{p}: missing key {missing[0]!r}')
    return out
