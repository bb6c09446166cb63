"""The console scripts of setup.py, the one list of this package's executables.

    python cmake/console_scripts.py SETUP_PY OUT_DIR PYTHON

CMakeLists.txt runs this at configure time: it reads ``entry_points['console_scripts']`` from
setup.py with :mod:`ast` (nothing is executed), and writes one wrapper script per entry into
OUT_DIR, with PYTHON in its ``#!`` line. The wrappers are installed into ``lib/trc_monitor/``,
where ``ros2 run trc_monitor NAME`` looks. The tests import :func:`console_scripts` too, so the
launch files and the wrappers are checked against the same list.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

WRAPPER = """#!{python}
# Generated from setup.py's console_scripts by cmake/console_scripts.py: do not edit.
import sys

from {module} import {func}

if __name__ == '__main__':
    sys.exit({func}())
"""


def console_scripts(setup_py: Path) -> dict[str, tuple[str, str]]:
    """``{name: (module, function)}`` of the ``setup(entry_points=...)`` call in ``setup_py``."""
    tree = ast.parse(Path(setup_py).read_text(encoding='utf-8'), filename=str(setup_py))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, 'id', None) == 'setup':
            for kw in node.keywords:
                if kw.arg == 'entry_points':
                    entry_points = ast.literal_eval(kw.value)
                    out = {}
                    for spec in entry_points.get('console_scripts', []):
                        name, _, target = (s.strip() for s in spec.partition('='))
                        module, _, func = target.partition(':')
                        if not (name and module and func):
                            raise ValueError(f'{setup_py}: bad console script {spec!r}')
                        out[name] = (module.strip(), func.strip())
                    return out
    raise ValueError(f'{setup_py}: no setup(entry_points=...) call')


def write_wrappers(setup_py: Path, out_dir: Path, python: str) -> list[Path]:
    """Write one executable wrapper per console script; returns their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (module, func) in sorted(console_scripts(setup_py).items()):
        path = out_dir / name
        path.write_text(WRAPPER.format(python=python, module=module, func=func),
                        encoding='utf-8')
        path.chmod(0o755)
        paths.append(path)
    return paths


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print('usage: console_scripts.py SETUP_PY OUT_DIR PYTHON', file=sys.stderr)
        return 2
    for path in write_wrappers(Path(argv[0]), Path(argv[1]), argv[2]):
        print(path.name)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
