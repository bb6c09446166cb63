"""One driver per fleet dataset: a lock file holding the driver's host and pid.

``DATASET/_lock`` is created exclusively (``O_CREAT | O_EXCL``) when ``trc fleet`` starts and
removed when it ends. A second driver on the same dataset is refused with one error naming
the holder. A lock left by a driver that died (same host, the pid no longer running) is stale:
it is removed and taken. A lock from another host cannot be checked and is never broken.
"""
from __future__ import annotations

import json
import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from trc_monitor.base.errors import InputError

LOCK_NAME = '_lock'


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:          # running, under another user
        return True
    return True


def _holder(path: Path) -> dict[str, object] | None:
    try:
        data = json.loads(path.read_text(encoding='utf-8'))
        return data if isinstance(data, dict) else None
    except (OSError, ValueError):
        return None


@contextmanager
def dataset_lock(dataset: Path) -> Iterator[Path]:
    """Hold the dataset's lock for the ``with`` block; refuse if another live driver holds it."""
    path = dataset / LOCK_NAME
    me = {'host': socket.gethostname(), 'pid': os.getpid()}
    for _attempt in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            h = _holder(path)
            pid = h.get('pid') if h else None
            if h and h.get('host') == me['host'] and isinstance(pid, int) and not _alive(pid):
                path.unlink(missing_ok=True)         # stale: its driver is gone
                continue
            who = (f'pid {pid} on {h.get("host")}' if h else 'an unreadable lock file')
            raise InputError(f'{dataset}: the dataset is in use by another trc fleet ({who}); '
                             f'if none runs, remove {path}') from None
        except OSError as err:
            raise InputError(f'{dataset}: cannot take the lock {path}: {err}') from err
        with os.fdopen(fd, 'w', encoding='utf-8') as fh:
            json.dump(me, fh)
        try:
            yield path
        finally:
            path.unlink(missing_ok=True)
        return
    raise InputError(f'{dataset}: cannot take the lock {path}')
