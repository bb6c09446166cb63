"""Read a bag in a child process, on the second core, while this process runs the monitor.

A replay is two loops in a row: read and decode a block of the bag, then push it through the
monitor core. Threads cannot overlap them (both hold the GIL for most of their work), so
:func:`read_ahead` forks a child that runs the reading loop and sends each item over a pipe
while the parent consumes the one before it. The items are the same objects the serial loop
makes, bit for bit: numpy arrays go through pickle protocol 5 as raw buffers.

Bounds. The pipe holds at most :data:`PIPE_BYTES` (1 MiB, two 16 s slices of 640 Hz IMU data at
about 0.4 MB each; 64 KiB where Linux refuses more), and a child blocks on it until the parent
reads, so memory stays a few slices deep, as in the serial loop. A slice written in one go
spares the two processes a switch for every 64 KiB. A frame's header is checked before its
body is read: at most :data:`MAX_FRAME_BYTES` of pickle and :data:`MAX_BUFFERS` buffers.

The report. The child fills its own copy of the reading report; its final state is sent at the
end and copied into the parent's, which must not be written to meanwhile. An exception in the
child is sent and raised again in the parent (a :class:`~trc_monitor.base.errors.TrcError`
keeps its class and text, so the command prints the same ``error:`` line). A child that dies
without a last frame (killed, out of memory) gives a :class:`~trc_monitor.base.errors.BagError`
naming how it ended. When the parent stops early (an error, Ctrl-C), it closes the pipe: a
child writing gets EPIPE and closes its reader, so that the reader's clean-up runs (the rosbags
decoder's temporary copy of a compressed bag). A child still reading after
:data:`STOP_GRACE_S` gets SIGTERM, which unwinds its reader the same way, and SIGKILL after
:data:`STOP_WAIT_S` more. A child whose parent dies gets SIGTERM from Linux
(``PR_SET_PDEATHSIG``).

Only where it is safe: Linux (``fork``; macOS's system libraries are not safe to use in a forked
child), at least two CPUs for this process and no other thread running, the library threads
included (forking a threaded process can leave locks held in the child): :func:`available`.
"""
from __future__ import annotations

import os
import pickle
import signal
import struct
import sys
import threading
import time
import traceback
from collections.abc import Callable, Generator, Iterator
from typing import Any, TypeVar, cast

from trc_monitor.base.errors import BagError, TrcError

T = TypeVar('T')

#: frame kinds: an item, the last frame (the child's report), an exception raised in the child
ITEM, END, FAILED = b'I', b'E', b'X'
_HEAD = struct.Struct('<cQI')                 # kind, pickle bytes, number of raw buffers
_LEN = struct.Struct('<Q')
#: the largest pickle and number of raw buffers a frame may announce
MAX_FRAME_BYTES, MAX_BUFFERS = 1 << 30, 64
#: how long a child stopped early has to end by itself, then after SIGTERM, before SIGKILL (s)
STOP_GRACE_S, STOP_WAIT_S = 0.5, 5.0
#: prctl's option for the signal a process gets when its parent ends (linux/prctl.h)
PR_SET_PDEATHSIG = 1
#: fcntl's command that sets a pipe's capacity (linux/fcntl.h), and the capacity asked for: a
#: couple of 16 s slices, within Linux's default /proc/sys/fs/pipe-max-size
F_SETPIPE_SZ, PIPE_BYTES = 1031, 1 << 20


def threads() -> int:
    """Threads of this process: the OS's count where /proc tells it, else Python's own."""
    try:
        return len(os.listdir('/proc/self/task'))
    except OSError:
        return threading.active_count()


def available() -> bool:
    """Whether :func:`read_ahead` can run here: Linux, two CPUs, a single thread.

    The thread count is the operating system's where /proc gives it, as CPython counts before
    warning that a fork may deadlock: a library's native thread (OpenBLAS starts one per core
    unless ``OPENBLAS_NUM_THREADS=1``, which ``trc replay`` sets) counts too.
    """
    if not sys.platform.startswith('linux') or threads() != 1:
        return False
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):      # no affinity call on this platform
        cpus = os.cpu_count() or 1
    return cpus >= 2


def _widen(fd: int) -> None:
    """Let the pipe hold :data:`PIPE_BYTES` (a slice or more), where Linux allows it."""
    try:
        import fcntl
        fcntl.fcntl(fd, F_SETPIPE_SZ, PIPE_BYTES)
    except (ImportError, OSError):     # an older kernel or a lower pipe-max-size: 64 KiB
        pass


def _write_all(fd: int, parts: list[Any]) -> None:
    views = [memoryview(p).cast('B') for p in parts]
    views = [v for v in views if v.nbytes]
    while views:
        done = os.writev(fd, views)
        while views and done >= views[0].nbytes:
            done -= views[0].nbytes
            views.pop(0)
        if done:
            views[0] = views[0][done:]


def _send(fd: int, kind: bytes, obj: Any) -> None:
    buffers: list[pickle.PickleBuffer] = []
    data = pickle.dumps(obj, protocol=5, buffer_callback=buffers.append)
    raws = [b.raw() for b in buffers]
    head = _HEAD.pack(kind, len(data), len(raws)) + b''.join(_LEN.pack(r.nbytes) for r in raws)
    _write_all(fd, [head, data, *raws])


def _read_exact(fd: int, n: int) -> bytearray | None:
    """``n`` bytes from ``fd``; None at end of file before the first byte; BagError if cut."""
    out = bytearray(n)
    view, got = memoryview(out), 0
    while got < n:
        k = os.readv(fd, [view[got:]])
        if k == 0:
            if got == 0:
                return None
            raise EOFError(f'a frame cut after {got} of {n} bytes')
        got += k
    return out


def _receive(fd: int) -> tuple[bytes, Any] | None:
    head = _read_exact(fd, _HEAD.size)
    if head is None:
        return None
    kind, size, count = _HEAD.unpack(head)
    if kind not in (ITEM, END, FAILED) or size > MAX_FRAME_BYTES or count > MAX_BUFFERS:
        raise EOFError(f'a bad frame header ({kind=}, {size=}, {count=})')
    lengths = _read_exact(fd, _LEN.size * count) if count else bytearray()
    if lengths is None:
        raise EOFError('a frame cut after its header')
    sizes = [_LEN.unpack_from(lengths, i * _LEN.size)[0] for i in range(count)]
    if sum(sizes) > MAX_FRAME_BYTES:
        raise EOFError(f'a frame of {sum(sizes)} buffer bytes')
    data = _read_exact(fd, size) if size else bytearray()
    raws = [_read_exact(fd, s) if s else bytearray() for s in sizes]
    if data is None or any(r is None for r in raws):
        raise EOFError('a frame cut before its body')
    return kind, pickle.loads(data, buffers=raws)


def _crossing(err: BaseException) -> BaseException:
    """``err`` as it will arrive in the parent, or a BagError with its text where it can't.

    Parent and child run the same code, so an exception that pickles and unpickles here
    does there too. One that is not a TrcError (a bug) carries the child's traceback as a note.
    """
    if not isinstance(err, TrcError):
        err.add_note('in the reading process:\n'
                     + ''.join(traceback.format_exception(err)).rstrip())
    try:
        pickle.loads(pickle.dumps(err, protocol=5))
    except Exception:  # noqa: BLE001 - any class that does not survive pickling
        return BagError(f'reading failed: {type(err).__name__}: {err}')
    return err


class _Stopped(BaseException):
    """Raised in the child by SIGTERM: the parent stopped early, or died."""


def _stop(signum: int, frame: Any) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)      # one stop: let the clean-up run
    raise _Stopped


def _die_with(parent: int) -> bool:
    """Ask Linux to send SIGTERM when the parent ends; False if it already has."""
    try:
        import ctypes
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):                  # no prctl: the pipe still tells
        pass
    return os.getppid() == parent


def _child(fd: int, make: Callable[[], Iterator[Any]], state: Callable[[], Any],
           parent: int) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)       # the parent stops the child
    signal.signal(signal.SIGTERM, _stop)
    if not _die_with(parent):
        return 1
    items = None
    try:
        items = make()
        for item in items:
            _send(fd, ITEM, item)
        _send(fd, END, state())
    except (BrokenPipeError, _Stopped):                # the parent has stopped or gone
        return 1
    except BaseException as err:  # noqa: BLE001 - every failure goes to the parent
        try:
            _send(fd, FAILED, _crossing(err))
        except OSError:
            return 1
        return 1
    finally:                     # the reader's own clean-up (temporary files, connections),
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # not to be cut short by a late stop
        close = getattr(items, 'close', None)
        if close is not None:
            try:
                close()
            except BaseException:  # noqa: BLE001 - stopping: nothing left to tell
                pass
    return 0


def _wait(pid: int, seconds: float) -> bool:
    """Whether the child ``pid`` ended (and was reaped) within ``seconds``."""
    deadline = time.monotonic() + seconds
    while True:
        try:
            done, _ = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            return True
        if done:
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.002)


def _stop_child(pid: int) -> None:
    """Stop a child whose pipe was just closed.

    A child that writes gets EPIPE and cleans up by itself; one busy reading gets SIGTERM after
    :data:`STOP_GRACE_S`, which unwinds its reader, and SIGKILL after :data:`STOP_WAIT_S` more.
    """
    for sig, wait in ((None, STOP_GRACE_S), (signal.SIGTERM, STOP_WAIT_S),
                      (signal.SIGKILL, None)):
        if sig is not None:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                return
        if wait is not None and _wait(pid, wait):
            return


def _ended(pid: int) -> str:
    """Reap the child; how it ended, in words."""
    try:
        _, status = os.waitpid(pid, 0)
    except ChildProcessError:
        return 'already reaped'
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        return f'killed by signal {sig} ({signal.Signals(sig).name})'
    return f'exit status {os.WEXITSTATUS(status)}'


def read_ahead(make: Callable[[], Iterator[T]], *, what: str, state: Callable[[], Any],
               restore: Callable[[Any], None]) -> Generator[T, None, None]:
    """The items of ``make()``, produced in a forked child while the caller consumes them.

    The child is forked before this returns, so it reads while the caller prepares to consume
    (``trc replay`` builds its monitor core meanwhile). Close the generator (or exhaust it),
    even one never iterated: that stops and reaps the child.

    Parameters
    ----------
    make : callable
        Returns the iterator to run in the child; its items must pickle.
    what : str
        What is read (a bag's path), for the error of a child that died.
    state, restore : callable
        ``state()`` is called in the child after the last item, and ``restore(value)`` with its
        result in the parent (the reading report's final state, copied back).

    Yields
    ------
    object
        The items, in order, equal to those of ``make()`` run here.

    Raises
    ------
    BaseException
        What the child's loop raised, raised again here.
    BagError
        The child ended without its last frame.

    Notes
    -----
    Where ``fork`` fails (no process or memory to spare), ``make()`` runs here instead.
    """
    items = _reading(make, what, state, restore)
    next(items)                        # up to the fork: the marker after it
    return cast(Generator[T, None, None], items)


def _reading(make: Callable[[], Iterator[T]], what: str, state: Callable[[], Any],
             restore: Callable[[Any], None]) -> Generator[T | None, None, None]:
    """:func:`read_ahead`'s generator: first None once the child is forked, then the items."""
    parent = os.getpid()
    r, w = os.pipe()
    _widen(w)
    try:
        pid = os.fork()
    except OSError:                                    # no process to spare: read here
        os.close(r)
        os.close(w)
        yield None
        yield from make()
        return
    if pid == 0:                                       # the child: never returns
        code = 1
        try:
            os.close(r)
            code = _child(w, make, state, parent)
        finally:
            os._exit(code)
    os.close(w)
    finished = False
    try:
        yield None                     # forked: the caller goes on while the child reads
        while True:
            try:
                frame = _receive(r)
            except EOFError as err:
                raise BagError(f'{what}: the reading process sent {err} '
                               f'({_ended(pid)})') from err
            if frame is None:
                raise BagError(f'{what}: the reading process ended before the end '
                               f'({_ended(pid)})')
            kind, obj = frame
            if kind == ITEM:
                yield obj
            elif kind == END:
                restore(obj)
                finished = True
                return
            else:
                finished = True
                if isinstance(obj, BaseException):
                    raise obj
                raise TrcError(f'{what}: reading failed: {obj!r}')
    finally:
        os.close(r)                    # a child writing gets EPIPE
        if not finished:
            _stop_child(pid)
        _ended(pid)
