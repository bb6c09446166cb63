"""Ctrl-C while a node executable starts (ros/entry.py): remembered, never dropped.

Python's own SIGINT handler raises KeyboardInterrupt wherever the interpreter is; in a callback
that the import machinery or the garbage collector runs (a weak reference's, as importlib's
module locks use), the exception is printed and dropped, and the node started as if no Ctrl-C
had come (``test_node_process.py`` saw ``trc_launch`` run on under load). The fake node modules
here send SIGINT from such a callback, deterministically.
"""
import os
import signal
import subprocess
import sys
import textwrap

import pytest

#: a node module whose import meets SIGINT inside a weak reference's callback
IN_A_CALLBACK = """
import os, signal, weakref
class Thing:
    pass
thing = Thing()
ref = weakref.ref(thing, lambda r: [os.kill(os.getpid(), signal.SIGINT), sum(range(1000))])
del thing                       # the callback runs here, inside the import
def main():
    print('main ran')
    return 3
"""


def _run_entry(tmp_path, source, call='entry.run("fakenode")'):
    (tmp_path / 'fakenode.py').write_text(textwrap.dedent(source))
    code = f'import signal, sys\nfrom trc_monitor.ros import entry\nsys.exit({call})'
    env = dict(os.environ, PYTHONPATH=f'{tmp_path}{os.pathsep}{os.environ.get("PYTHONPATH", "")}')
    return subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          env=env, timeout=30)


def test_ctrl_c_in_a_callback_of_the_import_stops_the_start(tmp_path):
    out = _run_entry(tmp_path, IN_A_CALLBACK)
    # before: 'Exception ignored in: <function <lambda> ...> KeyboardInterrupt', then the
    # node's main ran (exit 3)
    assert out.returncode == 0, out
    assert 'main ran' not in out.stdout
    assert out.stderr.strip() == 'fakenode: stopped while starting'


def test_ctrl_c_after_the_import_stops_the_node_as_soon_as_it_has_its_handler(tmp_path):
    # SIGINT after the imports, before the node's handler: spinning.init hands the node a stop
    # already set, and the signal raised nothing on the way
    out = _run_entry(tmp_path, """
        import os, signal
        def main():
            os.kill(os.getpid(), signal.SIGINT)
            from trc_monitor.ros.spinning import init
            import rclpy
            stop = init(['fakenode'])
            print('stop set' if stop.is_set() else 'stop not set')
            rclpy.shutdown()
            return 0
        """)
    assert out.returncode == 0, out
    assert out.stdout.strip() == 'stop set' and 'Traceback' not in out.stderr


def test_a_second_ctrl_c_while_starting_raises(tmp_path):
    # a start that hangs (here: a loop) is stopped by the second Ctrl-C
    out = _run_entry(tmp_path, """
        import os, signal, time
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGINT)
        while True:
            time.sleep(0.01)
        """)
    assert out.returncode == 0, out
    assert out.stderr.strip() == 'fakenode: stopped while starting'


def test_sigterm_while_importing_is_a_clean_stop_too(tmp_path):
    out = _run_entry(tmp_path, """
        import os, signal
        os.kill(os.getpid(), signal.SIGTERM)
        def main():
            print('main ran')
            return 3
        """)
    assert out.returncode == 0, out
    assert 'main ran' not in out.stdout
    assert out.stderr.strip() == 'fakenode: stopped while starting'


def test_the_nodes_own_handler_stays_after_its_main(tmp_path):
    # a node that set its handler keeps it to the process's end (a launcher's SIGINT to a
    # node on its way out then meets it, not Python's default)
    out = _run_entry(tmp_path, """
        import signal
        def mine(signum, frame):
            pass
        def main():
            signal.signal(signal.SIGINT, mine)
            signal.signal(signal.SIGTERM, mine)
            return 0
        """, call='(entry.run("fakenode"), print(__import__("signal").getsignal(2).__name__, '
                  '__import__("signal").getsignal(15).__name__))[0]')
    assert out.returncode == 0 and out.stdout.strip() == 'mine mine', out


def test_a_second_run_in_one_process_starts_afresh(tmp_path):
    # the first start was stopped; what comes after it in the same process is not stopped by
    # it: another run, or a node's own start outside one
    (tmp_path / 'quiet.py').write_text('def main():\n    return 5\n')
    out = _run_entry(tmp_path, IN_A_CALLBACK,
                     call='(entry.run("fakenode"), print(entry.asked_to_stop()), '
                          'print(entry.run("quiet")))[0]')
    assert out.returncode == 0 and out.stdout.split() == ['False', '5'], out


def test_the_handlers_before_are_back_after_the_run(tmp_path):
    # whatever they were (Python's own, or SIG_IGN in a shell's background job)
    out = _run_entry(tmp_path, 'def main():\n    return 0\n',
                     call='(before := [signal.getsignal(s) for s in entry.SIGNALS], '
                          'entry.run("fakenode"), '
                          'print([signal.getsignal(s) for s in entry.SIGNALS] == before))[1]')
    assert out.returncode == 0 and out.stdout.strip() == 'True', out


def test_the_launcher_asked_to_stop_while_starting_starts_no_node(monkeypatch):
    from trc_monitor.ros import entry, launch
    from trc_monitor.ros.launch_file import find_launch_file, read_launch_file
    monkeypatch.setattr(entry, '_ASKED', [signal.SIGINT])
    monkeypatch.setattr(launch.subprocess, 'Popen',
                        lambda *a, **k: pytest.fail('a node was started'))
    before = signal.getsignal(signal.SIGINT)
    nodes = read_launch_file(find_launch_file('comfort_monitor_sim'), {})
    assert launch.run_processes(nodes) == 0
    assert signal.getsignal(signal.SIGINT) is before


@pytest.mark.parametrize('command', ['play', 'record'])
def test_trc_play_and_record_do_not_drop_a_ctrl_c_while_rclpy_loads(command, tmp_path):
    # the node module (here a stand-in, loaded by a finder) meets SIGINT in a weak reference's
    # callback while it is imported: the command stops as interrupted, its node never runs
    node = {'play': 'bag_player', 'record': 'bag_recorder'}[command]
    source = IN_A_CALLBACK.replace('def main():', 'def main(*args, **kwargs):')
    argv = (['play', 'bags/isfahan_line1_50kmh'] if command == 'play'
            else ['record', str(tmp_path / 'out'), '--topics', '/imu/data'])
    code = textwrap.dedent(f"""
        import importlib.abc, importlib.util, sys
        class Finder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
            def find_spec(self, name, path, target=None):
                if name == 'trc_monitor.ros.{node}':
                    return importlib.util.spec_from_loader(name, self)
            def create_module(self, spec):
                return None
            def exec_module(self, module):
                exec({source!r}, module.__dict__)
        sys.meta_path.insert(0, Finder())
        from trc_monitor.cli import main
        sys.exit(main({argv!r}))
        """)
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=30, cwd=os.path.dirname(os.path.dirname(__file__)))
    assert out.returncode == 130, out
    assert 'main ran' not in out.stdout and out.stderr.strip() == 'error: interrupted', out
