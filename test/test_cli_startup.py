"""What a ``trc`` command loads at start-up (issue 18): only what it uses.

Each check runs a fresh interpreter and reads ``sys.modules`` after the import or the command
(no timing here: the start-up times are in benchmarks/bench_startup.py).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from trc_monitor.cli import COMMANDS, build_parser

#: heavy modules that no start-up path of the light commands may load
HEAVY = ('scipy.fft', 'scipy.signal', 'numba', 'dask', 'distributed', 'pyarrow', 'rosbags',
         'rclpy', 'matplotlib')


def loaded_after(code: str, heavy: tuple[str, ...] = HEAVY) -> list[str]:
    """The ``heavy`` modules in ``sys.modules`` after running ``code`` in a new interpreter."""
    probe = (f'import sys, json\n{code}\n'
             f'print(json.dumps([m for m in {list(heavy)!r} if m in sys.modules]))')
    out = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                         check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_of_the_cli_loads_no_heavy_module() -> None:
    assert loaded_after('import trc_monitor.cli') == []


@pytest.mark.parametrize('argv', [
    ['--help'],
    ['catalog'],
    ['catalog', 'lines', '--json'],
    ['predict', '--track', 'isfahan_fst', '--vehicle', 'isfahan_metro', '--speed-kmh', '50',
     '--severity', 'low'],
])
def test_light_commands_load_no_heavy_module(argv: list[str]) -> None:
    code = ('import contextlib, io\nfrom trc_monitor.cli import main\n'
            'with contextlib.redirect_stdout(io.StringIO()):\n'
            f'    try:\n        rc = main({argv!r})\n'
            '    except SystemExit as e:\n        rc = e.code\n'
            'assert rc == 0, rc')
    # the catalogs and the paper model are plain Python: not even numpy
    assert loaded_after(code, HEAVY + ('numpy',)) == []


def test_replay_loads_no_scipy_and_no_compiler() -> None:
    # the filters are numpy block filters and an indexed MCAP needs no compiled walk: a replay
    # of a sample bag (MCAP with zstd chunks and message indexes) loads neither
    bag = os.path.join(os.path.dirname(__file__), '..', 'bags', 'isfahan_line1_50kmh')
    code = ('import contextlib, io\nfrom trc_monitor.cli import main\n'
            'with contextlib.redirect_stdout(io.StringIO()):\n'
            f'    rc = main(["replay", {bag!r}])\n'
            'assert rc == 0, rc')
    assert loaded_after(code, ('scipy', 'numba', 'rosbags', 'rclpy')) == []


def test_a_command_loads_its_own_module_only() -> None:
    # `trc catalog` needs the catalogs, not the replay, simulation or fleet code
    code = ('import contextlib, io\nfrom trc_monitor.cli import main\n'
            "with contextlib.redirect_stdout(io.StringIO()):\n    main(['catalog'])\n"
            "mods = sorted(m for m in sys.modules if m.startswith('trc_monitor.cli.'))\n"
            'print(json.dumps(mods))')
    out = subprocess.run([sys.executable, '-c', 'import sys, json\n' + code],
                         capture_output=True, text=True, check=True, timeout=120)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == ['trc_monitor.cli.catalog']


def _help_lines(parser: object) -> dict[str, str]:
    sub = next(a for a in parser._actions if a.dest == 'command')  # type: ignore[attr-defined]
    return {a.dest: a.help for a in sub._choices_actions}


def test_the_help_table_matches_each_modules_own_parser() -> None:
    # `trc --help` shows COMMANDS' lines without importing the modules: they must say what the
    # modules' own add_parser says, for every command and in the same order
    full = _help_lines(build_parser())
    assert full == {name: text for name, (_, text) in COMMANDS.items()}
    assert list(full) == list(COMMANDS)


def test_help_lists_every_command_and_a_bad_command_is_an_argparse_error() -> None:
    wide = {**os.environ, 'COLUMNS': '200'}           # one help line per command
    out = subprocess.run([sys.executable, '-m', 'trc_monitor.cli', '--help'],
                         capture_output=True, text=True, timeout=120, env=wide)
    assert out.returncode == 0
    for name, (_, text) in COMMANDS.items():
        assert name in out.stdout and text in out.stdout
    bad = subprocess.run([sys.executable, '-m', 'trc_monitor.cli', 'replya'],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "invalid choice: 'replya'" in bad.stderr


def _frozen_during(call: str) -> dict[str, bool]:
    """What the garbage collector no longer sees while ``trc catalog lines`` runs, ``call``
    (``cli.console()`` or ``cli.main()``) in a new process: the command's module (imported by
    the call, its ``add_parser``), and an object the command makes."""
    code = ('import contextlib, gc, io, sys\nimport trc_monitor.cli as cli\n'
            "assert 'trc_monitor.cli.catalog' not in sys.modules\n"
            'seen = {}\n'
            'real = cli.command_module\n'
            'def command_module(name):\n'
            '    mod = real(name)\n'
            '    run = mod.run\n'
            '    def spy(args):\n'
            '        made = [object()]\n'
            '        tracked = [id(o) for o in gc.get_objects()]\n'
            "        seen['module'] = id(mod.add_parser) not in tracked\n"
            "        seen['made'] = id(made) not in tracked\n"
            '        return run(args)\n'
            '    mod.run = spy\n'
            '    return mod\n'
            'cli.command_module = command_module\n'
            "sys.argv = ['trc', 'catalog', 'lines']\n"
            'with contextlib.redirect_stdout(io.StringIO()):\n'
            f'    assert {call} == 0\n'
            'print(json.dumps(seen))')
    out = subprocess.run([sys.executable, '-c', 'import json\n' + code], capture_output=True,
                         text=True, check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_executable_freezes_the_imports_and_main_does_not() -> None:
    # the console script's entry freezes what the imports made, the command's module among
    # them, before the command runs; what the command makes stays the collector's. main() as
    # a library call, as in the tests, freezes nothing
    assert _frozen_during('cli.console()') == {'module': True, 'made': False}
    assert _frozen_during('cli.main()') == {'module': False, 'made': False}


def test_the_trc_executable_is_the_freezing_entry() -> None:
    import ast
    setup = (Path(__file__).resolve().parents[1] / 'setup.py').read_text(encoding='utf-8')
    scripts = [node.value for node in ast.walk(ast.parse(setup))
               if isinstance(node, ast.Constant) and isinstance(node.value, str)
               and node.value.startswith('trc =')]
    assert scripts == ['trc = trc_monitor.cli:console']
