"""Reading in a child process (storage/read_ahead.py): the same items, errors and reports.

The reference is the same iterator run in this process: every item must come back equal bit for
bit, every error with its class and text, and a replay must give the same records both ways.
"""
import itertools
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import asdict

import numpy as np
import pytest
from bag_data import sine_recording

from trc_monitor.app.replay import replay_bag
from trc_monitor.base.errors import BagError, InputError
from trc_monitor.cli import main
from trc_monitor.storage import read_ahead as ahead
from trc_monitor.storage.read_ahead import read_ahead
from trc_monitor.storage.writer import write_recording

pytestmark = pytest.mark.skipif(not sys.platform.startswith('linux'),
                                reason='reads ahead on Linux only')

CUSTOM = {'trc_monitor.line': 'tehran_line1', 'trc_monitor.vehicle': 'tehran_metro',
          'trc_monitor.start_chainage_m': '0.0'}


@pytest.fixture
def forks(monkeypatch):
    """Read ahead even where the test runner has threads; the pids of the children forked."""
    pids = []
    real = os.fork

    def fork():
        pid = real()
        if pid:
            pids.append(pid)
        return pid
    monkeypatch.setattr(ahead, 'available', lambda: True)
    monkeypatch.setattr(os, 'fork', fork)
    return pids


def reaped(pids):
    """True when children were forked and each has ended and been waited for (no zombie)."""
    if not pids:
        return False
    for pid in pids:
        try:
            os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            continue
        return False
    return True


def items():
    rng = np.random.default_rng(5)
    big = rng.normal(size=(300_000, 3))                 # 7.2 MB: many pipe buffers
    yield big
    yield big[::2, 1]                                   # not contiguous: pickled in band
    yield {'ints': np.arange(7, dtype=np.int64) * (1 << 60), 'empty': np.zeros((0, 3)),
           'text': 'ä', 'nan': np.array([np.nan, -0.0, np.inf])}
    yield (np.array([1.5]), None, 3)


def test_items_come_back_bit_for_bit(forks):
    got = list(read_ahead(items, what='test', state=lambda: None, restore=lambda s: None))
    want = list(items())
    assert len(got) == len(want)
    assert got[0].tobytes() == want[0].tobytes() and got[0].shape == want[0].shape
    assert got[1].tobytes() == want[1].tobytes()
    for key in ('ints', 'empty', 'nan'):
        assert got[2][key].tobytes() == want[2][key].tobytes()
        assert got[2][key].dtype == want[2][key].dtype
    assert got[2]['text'] == 'ä' and got[3][1:] == (None, 3)
    assert reaped(forks)


def test_the_state_of_the_child_is_restored_here():
    box = {'n': 0}

    def make():
        for i in range(3):
            box['n'] += 10          # in the child's copy only
            yield i

    seen = []
    got = list(read_ahead(make, what='test', state=lambda: dict(box), restore=seen.append))
    assert got == [0, 1, 2] and seen == [{'n': 30}] and box == {'n': 0}


def test_an_error_in_the_child_is_raised_here_after_its_items(forks):
    def make():
        yield 1
        yield 2
        raise BagError('bad.mcap: chunk 3 is cut')

    got = []
    with pytest.raises(BagError, match='^bad.mcap: chunk 3 is cut$'):
        for x in read_ahead(make, what='test', state=lambda: None, restore=lambda s: None):
            got.append(x)
    assert got == [1, 2] and reaped(forks)


class Unpicklable(Exception):
    def __init__(self):
        super().__init__('cannot cross')
        self.fn = lambda: None


def test_an_error_that_cannot_be_pickled_is_named():
    def make():
        raise Unpicklable()
        yield

    with pytest.raises(BagError, match='reading failed: Unpicklable: cannot cross'):
        list(read_ahead(make, what='test', state=lambda: None, restore=lambda s: None))


def _refuse(text):
    raise TypeError(f'cannot rebuild {text!r}')


def test_an_error_that_cannot_be_rebuilt_is_named():
    class NoRebuild(Exception):
        """Pickles, but its rebuild fails (as for an __init__ that wants other arguments).

        Made here, not at import: Dask's tblib registers picklers for the exception classes
        that exist when it loads."""

        def __reduce__(self):
            return _refuse, (str(self),)

    def make():
        raise NoRebuild('1 and 2')
        yield

    with pytest.raises(BagError, match='reading failed: NoRebuild: 1 and 2'):
        list(read_ahead(make, what='test', state=lambda: None, restore=lambda s: None))


def test_a_bug_in_the_child_keeps_its_class_and_traceback():
    def make():
        yield 1
        {}['missing']

    with pytest.raises(KeyError) as info:
        list(read_ahead(make, what='test', state=lambda: None, restore=lambda s: None))
    note = '\n'.join(info.value.__notes__)
    assert note.startswith('in the reading process:') and "{}['missing']" in note


def test_a_child_that_dies_gives_an_error_naming_how(forks):
    def make():
        yield 1
        os.kill(os.getpid(), signal.SIGKILL)
        yield 2

    with pytest.raises(BagError, match=r'^x.db3: the reading process ended before the end '
                                       r'\(killed by signal 9 \(SIGKILL\)\)$'):
        list(read_ahead(make, what='x.db3', state=lambda: None, restore=lambda s: None))
    assert reaped(forks)


def test_stopping_early_kills_and_reaps_the_child(forks):
    gen = read_ahead(lambda: itertools.count(), what='test', state=lambda: None,
                     restore=lambda s: None)
    assert [next(gen) for _ in range(3)] == [0, 1, 2]
    gen.close()                             # the child would run for ever
    assert reaped(forks)


def mark(path, text):
    """``text`` into ``path`` whole or not at all: the parent polls for the file, and a plain
    write let it read the file created but still empty (a CI run, 2026-12-22)."""
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(text)
    os.replace(tmp, path)


def test_the_child_reads_before_the_first_item_is_asked_for(tmp_path, forks):
    started = tmp_path / 'started'

    def make():
        mark(started, str(os.getpid()))         # in the child, before its first item
        yield from range(3)

    gen = read_ahead(make, what='test', state=lambda: None, restore=lambda s: None)
    assert len(forks) == 1                   # forked by the call, no item taken yet
    deadline = time.monotonic() + 10
    while not started.exists() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert started.read_text() == str(forks[0])
    assert list(gen) == [0, 1, 2] and reaped(forks)


def test_closing_a_reader_never_iterated_stops_and_reaps_its_child(tmp_path, forks):
    started, done = tmp_path / 'started', tmp_path / 'cleaned'

    def make():
        mark(started, 'yes')
        try:
            yield from itertools.count()         # would run for ever
        finally:
            done.write_text('yes')

    fds = len(os.listdir('/proc/self/fd'))
    gen = read_ahead(make, what='test', state=lambda: None, restore=lambda s: None)
    assert len(forks) == 1 and len(os.listdir('/proc/self/fd')) == fds + 1   # the pipe's end
    deadline = time.monotonic() + 10
    while not started.exists() and time.monotonic() < deadline:
        time.sleep(0.005)
    gen.close()                                  # never iterated: the child is reading
    assert reaped(forks) and done.read_text() == 'yes'
    assert len(os.listdir('/proc/self/fd')) == fds


def test_the_child_runs_at_most_two_items_ahead(tmp_path):
    log = tmp_path / 'made'
    log.write_text('')
    payload = np.zeros(ahead.PIPE_BYTES // 8 + 1)   # more than the pipe holds

    def make():
        for i in range(12):
            with log.open('a') as f:
                f.write(f'{i}\n')
            yield i, payload

    worst = 0
    for i, _ in read_ahead(make, what='test', state=lambda: None, restore=lambda s: None):
        time.sleep(0.02)                    # time for a child without a bound to run ahead
        made = max(int(x) for x in log.read_text().split())
        worst = max(worst, made - i)
    # one item being written into the pipe, the next one made: at most 2 beyond this one
    assert worst <= 2


def test_the_pipe_holds_a_slice_where_linux_allows():
    import fcntl
    r, w = os.pipe()
    try:
        ahead._widen(w)
        got = fcntl.fcntl(w, 1032)                 # F_GETPIPE_SZ
        with open('/proc/sys/fs/pipe-max-size') as f:
            limit = int(f.read())
        assert got == (ahead.PIPE_BYTES if ahead.PIPE_BYTES <= limit else 65536)
    finally:
        os.close(r)
        os.close(w)


def test_available_only_without_other_threads():
    stop = threading.Event()
    before = ahead.threads()
    th = threading.Thread(target=stop.wait)
    th.start()
    try:
        assert ahead.threads() == before + 1 and not ahead.available()
    finally:
        stop.set()
        th.join()


@pytest.mark.parametrize('threads, cpus, want', [(1, {0, 1}, True), (1, {3}, False),
                                                 (2, {0, 1}, False), (1, {0, 1, 2, 3}, True)])
def test_available_wants_one_thread_and_two_cpus(monkeypatch, threads, cpus, want):
    monkeypatch.setattr(ahead, 'threads', lambda: threads)
    monkeypatch.setattr(os, 'sched_getaffinity', lambda pid: cpus)
    assert ahead.available() is want


@pytest.mark.parametrize('value, want', [(None, '1'), ('', '1'), ('  ', '1'), ('1', '1'),
                                         ('3', '3')])
def test_replay_runs_openblas_on_one_thread_unless_told(value, want):
    env = {k: v for k, v in os.environ.items() if k != 'OPENBLAS_NUM_THREADS'}
    if value is not None:
        env['OPENBLAS_NUM_THREADS'] = value
    code = ('import os; from trc_monitor.cli import one_blas_thread; one_blas_thread("catalog");'
            ' a = os.environ.get("OPENBLAS_NUM_THREADS"); one_blas_thread("replay");'
            ' import numpy; from trc_monitor.storage.read_ahead import threads;'
            ' import json; print(json.dumps([a, os.environ["OPENBLAS_NUM_THREADS"], threads()]))')
    out = json.loads(subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                                    text=True, check=True).stdout)
    assert out[0] == value and out[1] == want          # catalog leaves it; replay sets it
    if want == '1':                             # no OpenBLAS worker: the process is alone
        assert out[2] == 1


def test_stopping_early_lets_the_child_clean_up(tmp_path, forks):
    done = tmp_path / 'cleaned'

    def make():
        try:
            yield from itertools.count()
        finally:
            done.write_text('yes')              # in the child, as a reader's clean-up

    gen = read_ahead(make, what='test', state=lambda: None, restore=lambda s: None)
    assert [next(gen) for _ in range(3)] == [0, 1, 2]
    gen.close()
    assert done.read_text() == 'yes' and reaped(forks)


def test_a_child_busy_reading_is_stopped_and_cleans_up(tmp_path, forks):
    done = tmp_path / 'cleaned'

    def make():
        try:
            yield 0
            time.sleep(60)                  # a long read with nothing to write
            yield 1
        finally:
            done.write_text('yes')

    gen = read_ahead(make, what='test', state=lambda: None, restore=lambda s: None)
    assert next(gen) == 0
    t0 = time.monotonic()
    gen.close()
    waited = time.monotonic() - t0
    assert done.read_text() == 'yes' and reaped(forks)
    # the grace, then SIGTERM: well before the sleep or the SIGKILL deadline
    assert ahead.STOP_GRACE_S <= waited < ahead.STOP_GRACE_S + ahead.STOP_WAIT_S


def test_a_child_goes_with_its_killed_parent(tmp_path):
    done, pidfile = tmp_path / 'cleaned', tmp_path / 'child'
    script = f"""
import os, time
from trc_monitor.storage import read_ahead as ahead
real = os.fork
def fork():
    pid = real()
    if pid:
        open({str(pidfile)!r}, 'w').write(str(pid))
    return pid
os.fork = fork
def make():
    try:
        yield 0
        time.sleep(60)          # a long read with nothing to write: only a signal stops it
        yield 1
    finally:
        open({str(done)!r}, 'w').write('yes')
gen = ahead.read_ahead(make, what='t', state=lambda: None, restore=lambda s: None)
next(gen)
print('reading', flush=True)
time.sleep(60)
"""
    p = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline() == 'reading\n'
    child = int(pidfile.read_text())
    p.kill()
    p.wait()
    deadline = time.monotonic() + 20
    while os.path.exists(f'/proc/{child}') and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not os.path.exists(f'/proc/{child}') and done.read_text() == 'yes'
    assert p.stdout.read() == ''                # the pipe is closed: nothing holds it


def test_a_bad_frame_header_is_refused(monkeypatch):
    r, w = os.pipe()
    os.write(w, ahead._HEAD.pack(ahead.ITEM, ahead.MAX_FRAME_BYTES + 1, 0))
    os.close(w)
    with pytest.raises(EOFError, match='bad frame header'):
        ahead._receive(r)
    os.close(r)


@pytest.fixture(scope='module', params=['mcap', 'sqlite3'])
def bag(request, tmp_path_factory):
    path = tmp_path_factory.mktemp('ra') / 'sine'
    return write_recording(path, sine_recording(40.0, custom=CUSTOM), storage=request.param)


def records(done):
    res = done.result
    return ([asdict(x) for x in res.indices], [asdict(x) for x in res.segments],
            [asdict(x) for x in res.alerts], [asdict(x) for x in res.blocks],
            asdict(res.report), res.counters)


def test_a_fork_that_fails_reads_here(monkeypatch):
    def fail():
        raise BlockingIOError(11, 'Resource temporarily unavailable')
    monkeypatch.setattr(os, 'fork', fail)
    assert list(read_ahead(lambda: iter(range(4)), what='test', state=lambda: None,
                           restore=lambda s: None)) == [0, 1, 2, 3]


def test_a_replay_gives_the_same_records_both_ways(bag, forks):
    serial = records(replay_bag(bag, read_ahead=False))
    assert not forks
    ahead_ = records(replay_bag(bag, read_ahead=True))
    assert len(forks) == 1
    assert repr(ahead_) == repr(serial)           # repr: NaN fields compare equal as text
    assert len(serial[0]) > 20 and serial[4]['messages']['/imu/data'] == 40 * 640
    assert reaped(forks)


def test_a_damaged_bag_reports_the_same_problems_both_ways(bag, tmp_path, forks):
    data = next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3')).read_bytes()
    cut = tmp_path / 'cut'
    cut.mkdir()
    (cut / 'metadata.yaml').write_bytes((bag / 'metadata.yaml').read_bytes())
    name = next(p.name for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))
    (cut / name).write_bytes(data[:len(data) * 2 // 3])
    outcomes = []
    for flag in (False, True):
        try:
            outcomes.append(records(replay_bag(cut, read_ahead=flag)))
        except BagError as err:
            outcomes.append(('error', str(err)))
    assert repr(outcomes[0]) == repr(outcomes[1]) and len(forks) == 1
    assert reaped(forks)


def test_the_core_failing_stops_the_child(bag, monkeypatch, forks):
    from trc_monitor.monitor.core import MonitorCore

    def boom(self, *a, **k):
        raise InputError('core refused')
    monkeypatch.setattr(MonitorCore, 'push_imu', boom)
    with pytest.raises(InputError, match='core refused'):
        replay_bag(bag, read_ahead=True)
    assert len(forks) == 1 and reaped(forks)


def test_the_command_prints_the_same_report_both_ways(bag, capsys, forks):
    outs = []
    for flag in ('--read-ahead', '--no-read-ahead'):
        assert main(['replay', str(bag), flag, '--json']) == 0
        outs.append(capsys.readouterr().out)
    assert outs[0] == outs[1] and '"segments"' in outs[0] and len(forks) == 1


@pytest.mark.skipif(not os.path.exists(f'/proc/self/task/{os.getpid()}/children')
                    or len(os.sched_getaffinity(0)) < 2
                    or os.environ.get('OPENBLAS_NUM_THREADS', '1').strip() not in ('', '1'),
                    reason='needs /proc/PID/task/TID/children, two CPUs, one OpenBLAS thread')
def test_ctrl_c_gives_one_line_and_stops_the_reading_child(tmp_path):
    bag = write_recording(tmp_path / 'long', sine_recording(300.0, custom=CUSTOM))
    p = subprocess.Popen([sys.executable, '-m', 'trc_monitor.cli', 'replay', str(bag),
                          '--read-ahead'], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    child = None
    deadline = time.monotonic() + 60
    while child is None and p.poll() is None and time.monotonic() < deadline:
        kids = []
        for task in os.listdir(f'/proc/{p.pid}/task'):
            with open(f'/proc/{p.pid}/task/{task}/children') as f:
                kids += f.read().split()
        child = int(kids[0]) if kids else None
    assert child is not None, 'the replay ended before its reading child was seen'
    os.kill(child, signal.SIGSTOP)          # the parent now waits on the pipe
    time.sleep(0.2)
    os.killpg(p.pid, signal.SIGINT)         # what Ctrl-C in a terminal sends
    err = p.communicate(timeout=60)[1]
    assert p.returncode == 130 and err == 'error: interrupted\n'
    assert not os.path.exists(f'/proc/{child}')


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_the_rosbags_decoder_on_damaged_bytes_gives_no_traceback(storage, tmp_path, capsys):
    """Bytes spoilt inside the data: rosbags' plugins raise their libraries' errors (zstd,
    apsw, UTF-8); each is one error line or a noted stop, as with the fast decoder."""
    bag = write_recording(tmp_path / 'b', sine_recording(20.0, custom=CUSTOM), storage=storage)
    f = next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))
    data = f.read_bytes()
    rng = np.random.default_rng(11)
    codes = set()
    for case in range(12):
        spoilt = bytearray(data)
        at = rng.integers(len(data) // 10, len(data), 8)
        spoilt_bytes = rng.integers(0, 256, at.size, dtype=np.uint8)
        for i, v in zip(at.tolist(), spoilt_bytes.tolist()):
            spoilt[i] = v
        f.write_bytes(bytes(spoilt))
        code = main(['replay', str(bag), '--decoder', 'rosbags', '--no-read-ahead', '--json'])
        out, err = capsys.readouterr()
        assert code in (0, 2), case
        assert 'Traceback' not in err and (code == 0 or err.startswith('error: '))
        codes.add(code)
    assert codes                                # 12 spoilt files went through
