"""The one writable check for outputs, done by every command that writes before any work.

A command names each output as a file (``writable_file``) or a folder (``writable_dir``). The
check refuses, with one :class:`~trc_monitor.base.errors.InputError` naming the option and
the path:

- a file output whose folder is missing or is not a folder, or that exists and is not a regular
  file, or that cannot be written;
- a folder output that exists and is not a writable folder, or that does not exist and whose
  nearest existing parent is not a writable folder (it would be created there).

``os.access`` answers for the real user; root passes every permission bit, so the cases that
fail for root too are those of the path itself: a missing folder, or a path under a file.
"""
from __future__ import annotations

import os
from pathlib import Path

from trc_monitor.base.errors import InputError


def _nearest_existing(p: Path) -> Path:
    q = p
    while not q.exists() and q != q.parent:
        q = q.parent
    return q


def _usable_dir(option: str, p: Path, d: Path, what: str) -> None:
    if not d.is_dir():
        raise InputError(f'{option} {str(p)!r}: {d} is not a folder; {what}')
    if not os.access(d, os.W_OK | os.X_OK):
        raise InputError(f'{option} {str(p)!r}: the folder {d} is not writable')


def writable_file(option: str, path: str | Path) -> Path:
    """Check that the file ``path`` can be written (its folder exists); return it as a Path."""
    p = Path(path)
    if p.exists() or p.is_symlink():
        if not p.is_file():
            raise InputError(f'{option} {str(p)!r}: exists and is not a regular file')
        if not os.access(p, os.W_OK):
            raise InputError(f'{option} {str(p)!r}: the file is not writable')
    parent = p.parent if str(p.parent) else Path('.')
    if not parent.exists():
        base = _nearest_existing(parent.absolute())
        if not base.is_dir():
            raise InputError(f'{option} {str(p)!r}: {base} is not a folder')
        raise InputError(f'{option} {str(p)!r}: the folder {parent} does not exist')
    _usable_dir(option, p, parent, 'cannot write the file there')
    return p


def writable_dir(option: str, path: str | Path) -> Path:
    """Check that the folder ``path`` exists writable, or can be created; return it."""
    p = Path(path)
    if p.exists():
        _usable_dir(option, p, p, 'give a folder')
        return p
    base = _nearest_existing(p.absolute())
    _usable_dir(option, p, base, 'cannot create the folder under it')
    return p
