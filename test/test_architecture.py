"""The import contract of the layers (docs/architecture.md).

Each package of ``trc_monitor`` sits in one layer and imports only from layers below it (or
from itself): an upward import fails this test, and so does a cross-package import of a private
name (``from trc_monitor.x.y import _z`` or of a ``_module`` from another package). Imports inside
functions count as well: a lazy import is still a dependency. Only ``trc_monitor/ros/`` may
import rclpy or the ROS message packages (test_project also imports the core without rclpy).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / 'trc_monitor'

#: bottom to top; packages in one tuple are one layer (they may not import each other upward
#: either: same-layer packages may import each other only where listed in SAME_LAYER)
LAYERS: tuple[tuple[str, ...], ...] = (
    ('base',),
    ('comfort', 'catalog'),
    ('prediction',),
    ('simulation',),
    ('monitor',),
    ('storage',),
    ('app',),
    ('cli', 'ros'),
)
#: the only imports allowed between packages of one layer: `trc play` / `trc record` start the
#: bag player and recorder nodes
SAME_LAYER = {('cli', 'ros')}
ROS_IMPORTS = ('rclpy', 'rcl_interfaces', 'builtin_interfaces', 'rosgraph_msgs', 'std_msgs',
               'sensor_msgs', 'nav_msgs', 'diagnostic_msgs', 'lifecycle_msgs',
               'trc_monitor_msgs')
RANK = {pkg: i for i, layer in enumerate(LAYERS) for pkg in layer}


def modules() -> list[Path]:
    return sorted(p for p in PKG.rglob('*.py') if '__pycache__' not in p.parts)


def package_of(path: Path) -> str:
    rel = path.relative_to(PKG).parts
    return rel[0] if len(rel) > 1 else '<top>'


def imports(path: Path) -> list[tuple[int, str, tuple[str, ...]]]:
    """(line, module, names) of every import in the file, at any depth."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.append((node.lineno, node.module, tuple(a.name for a in node.names)))
        elif isinstance(node, ast.ImportFrom):
            out.append((node.lineno, '.' * node.level + (node.module or ''), ()))
        elif isinstance(node, ast.Import):
            out.extend((node.lineno, a.name, ()) for a in node.names)
    return out


def violations(path: Path) -> list[str]:
    src = package_of(path)
    where = path.relative_to(ROOT)
    found = []
    for line, mod, names in imports(path):
        parts = mod.split('.')
        if mod.startswith('.'):
            found.append(f'{where}:{line}: relative import {mod!r} (use absolute imports)')
            continue
        if parts[0] in ROS_IMPORTS and src != 'ros':
            found.append(f'{where}:{line}: {mod} outside trc_monitor/ros/')
        if parts[0] != 'trc_monitor' or len(parts) < 2:
            continue
        dst = parts[1]
        if dst not in RANK:
            found.append(f'{where}:{line}: {mod}: package {dst!r} is in no layer')
            continue
        if dst != src:
            if RANK[dst] > RANK[src] or (RANK[dst] == RANK[src]
                                         and (src, dst) not in SAME_LAYER):
                found.append(f'{where}:{line}: {src} (layer {RANK[src]}) imports {mod} '
                             f'(layer {RANK[dst]})')
            private = [p for p in parts[2:] if p.startswith('_') and p != '__init__']
            private += [n for n in names if n.startswith('_')]
            if private:
                found.append(f'{where}:{line}: private {private[0]!r} of {dst} used by {src}')
    return found


def test_every_package_is_in_one_layer():
    packages = {p.name for p in PKG.iterdir() if p.is_dir() and (p / '__init__.py').exists()}
    assert packages == set(RANK), 'a package is missing from LAYERS, or LAYERS names a ghost'
    top_modules = sorted(p.name for p in PKG.glob('*.py') if p.name != '__init__.py')
    assert top_modules == [], 'top-level modules belong in a layer (base/ for shared basics)'


@pytest.mark.parametrize('path', modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_imports_go_down_the_layers(path):
    assert violations(path) == []


def test_the_contract_catches_an_upward_and_a_private_import(tmp_path, monkeypatch):
    # the checker itself, on files it must refuse (the contract is no check that cannot fail)
    fake = tmp_path / 'trc_monitor'
    (fake / 'comfort').mkdir(parents=True)
    bad = fake / 'comfort' / 'bad.py'
    bad.write_text('def f():\n'
                   '    from trc_monitor.monitor.core import MonitorCore\n'
                   '    from trc_monitor.base.validate import _private\n'
                   '    import rclpy\n', encoding='utf-8')
    monkeypatch.setattr(__import__(__name__), 'PKG', fake)
    monkeypatch.setattr(__import__(__name__), 'ROOT', tmp_path)
    found = violations(bad)
    assert len(found) == 3
    assert 'comfort (layer 1) imports trc_monitor.monitor.core (layer 4)' in found[0]
    assert "private '_private'" in found[1]
    assert 'rclpy outside trc_monitor/ros/' in found[2]
