"""The launch files: parse (no ROS launch on PyPI), name real executables, point at installed
parameter files; the Python and XML forms agree; trc_launch reads the same XML."""
import ast
import importlib.util
import re
import signal
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from trc_monitor.base.errors import InputError
from trc_monitor.ros.launch import exit_code, find_executable, main
from trc_monitor.ros.launch_file import find_launch_file, read_launch_file

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'launch'
NAMES = ('comfort_monitor', 'comfort_monitor_sim')


def console_scripts():
    spec = importlib.util.spec_from_file_location('console_scripts',
                                                  ROOT / 'cmake' / 'console_scripts.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.console_scripts(ROOT / 'setup.py')


def installed_share_files():
    """Files under share/trc_monitor/ that CMakeLists.txt installs (install(DIRECTORY ...))."""
    text = (ROOT / 'CMakeLists.txt').read_text()
    (dirs,) = re.findall(r'install\(DIRECTORY ([\w ]+) DESTINATION "share/\$\{PROJECT_NAME\}"',
                         text)
    return {p.relative_to(ROOT).as_posix() for d in dirs.split() for p in (ROOT / d).rglob('*')
            if p.is_file()}


def xml_nodes(path):
    """(exec, name, param file relative to the share folder) of each <node>, by xml.etree."""
    out = []
    root = ET.parse(path).getroot()
    args = {a.get('name'): a.get('default') for a in root.iter('arg')}
    for node in root.iter('node'):
        assert node.get('pkg') == 'trc_monitor'
        params = []
        for p in node.iter('param'):
            m = re.fullmatch(r'\$\(var (\w+)\)', p.get('from'))
            value = args[m.group(1)] if m else p.get('from')
            params.append(value.replace('$(find-pkg-share trc_monitor)/', ''))
        out.append((node.get('exec'), node.get('name'), tuple(params)))
    return out


def py_nodes(path):
    """The same, from the Node(...) calls of a Python launch file, by ast (nothing is run)."""
    tree = ast.parse(path.read_text())
    args = {}
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, 'id', '') == 'DeclareLaunchArgument':
            kw = {k.arg: k.value for k in call.keywords}
            join = kw['default_value']
            parts = [e.value for e in join.args[0].elts if isinstance(e, ast.Constant)]
            assert ast.unparse(join.args[0].elts[0]) == "FindPackageShare('trc_monitor')"
            args[call.args[0].value] = '/'.join(parts)
    configs = {a.targets[0].id: a.value.args[0].value for a in ast.walk(tree)
               if isinstance(a, ast.Assign) and isinstance(a.value, ast.Call)
               and getattr(a.value.func, 'id', '') == 'LaunchConfiguration'}
    out = []
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, 'id', '') == 'Node':
            kw = {k.arg: k.value for k in call.keywords}
            assert kw['package'].value == 'trc_monitor'
            params = ()
            if 'parameters' in kw:
                params = tuple(args[configs[e.id]] for e in kw['parameters'].elts)
            out.append((kw['executable'].value, kw['name'].value, params))
    assert any(isinstance(n, ast.FunctionDef) and n.name == 'generate_launch_description'
               for n in tree.body)
    return out


@pytest.mark.parametrize('name', NAMES)
def test_xml_and_python_forms_agree_and_name_real_executables(name):
    xml = xml_nodes(LAUNCH / f'{name}.launch.xml')
    py = py_nodes(LAUNCH / f'{name}.launch.py')
    assert sorted(xml) == sorted(py) and xml
    scripts = console_scripts()
    installed = installed_share_files()
    for exe, _, params in xml:
        assert exe in scripts, f'{exe} is not a console script of setup.py'
        for f in params:
            assert (ROOT / f).is_file() and f in installed, f'{f} is not installed'
    assert f'launch/{name}.launch.xml' in installed and f'launch/{name}.launch.py' in installed


def test_the_sim_launch_adds_interaction_sim_to_the_monitor():
    assert [n[0] for n in xml_nodes(LAUNCH / 'comfort_monitor.launch.xml')] == [
        'comfort_monitor']
    assert sorted(n[0] for n in xml_nodes(LAUNCH / 'comfort_monitor_sim.launch.xml')) == [
        'comfort_monitor', 'interaction_sim']


def test_trc_launch_reads_the_same_description(tmp_path):
    path = find_launch_file('comfort_monitor_sim')      # the checkout's or an install's
    nodes = read_launch_file(path)
    by_exec = {n.executable: n for n in nodes}
    share = path.resolve().parent.parent
    assert by_exec['comfort_monitor'].params_files[0].resolve() == (
        share / 'config' / 'comfort_monitor.yaml').resolve()
    assert by_exec['comfort_monitor'].params_files[0].is_file()
    assert by_exec['interaction_sim'].params_files == ()
    (other,) = read_launch_file(find_launch_file('comfort_monitor'),
                                {'params_file': str(tmp_path / 'p.yaml')})
    assert other.params_files == (tmp_path / 'p.yaml',)


@pytest.mark.parametrize('body,match', [
    ('<node pkg="other" exec="x"/>', "node of package 'other'"),
    ('<node pkg="trc_monitor" exec="x"><param from="$(env HOME)"/></node>',
     r'substitution \$\(env HOME\) is not supported'),
    ('<node pkg="trc_monitor" exec="x"><param from="$(var nope)"/></node>',
     r'\$\(var nope\) names no <arg>'),
    ('<include file="x"/>', '<include> is not supported'),
    ('<arg name="a"/>', "launch argument 'a' has no default")])
def test_a_launch_file_trc_launch_cannot_run_is_refused(tmp_path, body, match):
    path = tmp_path / 'x.launch.xml'
    path.write_text(f'<launch>{body}</launch>')
    with pytest.raises(InputError, match=match):
        read_launch_file(path)


def test_an_unknown_launch_argument_and_file_are_errors(capsys):
    with pytest.raises(InputError, match="unknown launch argument 'nope'"):
        read_launch_file(find_launch_file('comfort_monitor'), {'nope': '1'})
    assert main(['--launch', 'no_such_launch']) == 2
    assert "launch file 'no_such_launch.launch.xml' not found" in capsys.readouterr().err


def test_node_executables_are_found_in_a_colcon_lib_folder(tmp_path, monkeypatch):
    lib = tmp_path / 'lib' / 'trc_monitor'
    lib.mkdir(parents=True)
    exe = lib / 'trc_test_only_node'
    exe.write_text('#!/bin/sh\n')
    exe.chmod(0o755)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    assert find_executable('trc_test_only_node') == exe
    with pytest.raises(Exception, match="executable 'trc_no_such_node' not found"):
        find_executable('trc_no_such_node')


def test_a_child_s_end_as_the_launcher_s_exit_code():
    assert exit_code(0, stopped=True) == 0
    assert exit_code(2, stopped=False) == 2
    assert exit_code(-signal.SIGINT, stopped=True) == 0          # the stop it was sent
    assert exit_code(-signal.SIGINT, stopped=False) == 130       # a shell's 128 + 2
    assert exit_code(-signal.SIGKILL, stopped=True) == 137       # 128 + 9, not 256 - 9
