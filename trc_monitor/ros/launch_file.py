"""The nodes of a ROS 2 XML launch file, read without ROS launch (which is not on PyPI).

Only what this package's own ``launch/*.launch.xml`` use is understood: ``<arg name default>``,
``<node pkg exec name namespace>`` with ``<param from=...>``, and the substitutions
``$(var NAME)`` and ``$(find-pkg-share trc_monitor)``. Anything else is an error naming it, so a
launch file that trc_launch would misread is refused rather than half-run.
"""
from __future__ import annotations

import os
import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from trc_monitor.base.errors import InputError

PACKAGE = 'trc_monitor'
_SUBST = re.compile(r'\$\(([a-z-]+)\s+([^)\s]+)\)')


@dataclass(frozen=True, kw_only=True)
class LaunchNode:
    """One ``<node>`` of a launch file, its substitutions resolved."""
    executable: str
    name: str
    namespace: str = ''
    params_files: tuple[Path, ...] = ()


def launch_dirs() -> list[Path]:
    """Folders of launch files: the checkout's ``launch/``, then ``share/trc_monitor/launch``
    under the Python prefix and every ``AMENT_PREFIX_PATH`` entry (colcon and pip installs)."""
    prefixes = [sys.prefix] + [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(
        os.pathsep) if p]
    return ([Path(__file__).resolve().parents[2] / 'launch']
            + [Path(p) / 'share' / PACKAGE / 'launch' for p in prefixes])


def find_launch_file(name: str) -> Path:
    """A launch file given as a path, or by name (``comfort_monitor`` or
    ``comfort_monitor.launch.xml``) in :func:`launch_dirs`."""
    if os.sep in name or Path(name).is_file():
        path = Path(name)
        if not path.is_file():
            raise InputError(f'launch file {name!r} not found')
        return path
    file = name if name.endswith('.launch.xml') else f'{name}.launch.xml'
    for d in launch_dirs():
        if (d / file).is_file():
            return d / file
    raise InputError(f'launch file {file!r} not found in: '
                      + ', '.join(str(d) for d in launch_dirs()))


def _share_dir(path: Path) -> Path:
    """``$(find-pkg-share trc_monitor)`` for a launch file at ``<share>/launch/X.launch.xml``."""
    return path.resolve().parent.parent


def read_launch_file(path: Path, args: dict[str, str] | None = None) -> list[LaunchNode]:
    """The nodes of the XML launch file ``path``; ``args`` override its ``<arg>`` defaults."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as err:
        raise InputError(f'{path}: cannot read the launch file: {err}') from err
    if root.tag != 'launch':
        raise InputError(f'{path}: root element is <{root.tag}>, expected <launch>')
    values: dict[str, str] = {}
    given = dict(args or {})

    def resolve(text: str) -> str:
        def one(m: re.Match[str]) -> str:
            kind, arg = m.group(1), m.group(2)
            if kind == 'var':
                if arg not in values:
                    raise InputError(f'{path}: $(var {arg}) names no <arg>')
                return values[arg]
            if kind == 'find-pkg-share' and arg == PACKAGE:
                return str(_share_dir(path))
            raise InputError(f'{path}: substitution $({kind} {arg}) is not supported')
        return _SUBST.sub(one, text)

    nodes = []
    for el in root:
        if el.tag == 'arg':
            name = el.get('name', '')
            if name in given:
                values[name] = given.pop(name)
            elif el.get('default') is not None:
                values[name] = resolve(el.get('default', ''))
            else:
                raise InputError(f'{path}: launch argument {name!r} has no default; give it')
        elif el.tag == 'node':
            if el.get('pkg') != PACKAGE:
                raise InputError(f'{path}: node of package {el.get("pkg")!r}; only '
                                  f'{PACKAGE!r} nodes can be started without ROS launch')
            files = []
            for p in el:
                if p.tag != 'param' or p.get('from') is None:
                    raise InputError(f'{path}: <{p.tag}> inside <node> is not supported')
                files.append(Path(resolve(p.get('from', ''))))
            executable = el.get('exec', '')
            nodes.append(LaunchNode(executable=executable, name=el.get('name', executable),
                                    namespace=el.get('namespace', ''),
                                    params_files=tuple(files)))
        else:
            raise InputError(f'{path}: <{el.tag}> is not supported without ROS launch')
    if given:
        raise InputError(f'{path}: unknown launch argument {sorted(given)[0]!r}; known: '
                          + ', '.join(values))
    return nodes
