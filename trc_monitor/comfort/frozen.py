"""Fast construction of the frozen dataclasses that the stream hot paths return by the thousand.

A frozen dataclass's generated ``__init__`` sets each field through ``object.__setattr__`` (about
1.5 us for eight fields); the monitor core makes several such records per second of data and
per window. :func:`maker` gives a constructor that fills the instance's ``__dict__`` in one
step, for classes where that is the same object: a plain (not slotted) frozen dataclass without
``__post_init__`` or init-only fields, called with every field by keyword. The result compares
equal to, and has the ``repr`` and ``__dict__`` of, the instance ``cls(**fields)`` would make
(``test/test_core_speed.py``).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar('T')


def maker(cls: type[T]) -> Callable[..., T]:
    """A keyword-only constructor of ``cls`` that skips the per-field ``__setattr__``.

    Every field must be passed, in field order (no defaults are filled in; the order is that
    of the instance's ``__dict__``); the made function raises TypeError otherwise. Raises
    TypeError for a class where the shortcut would not make the same object.
    """
    if not dataclasses.is_dataclass(cls) or '__slots__' in cls.__dict__:
        raise TypeError(f'{cls!r} is not a plain dataclass')
    if hasattr(cls, '__post_init__') or any(
            isinstance(f.type, dataclasses.InitVar) or not f.init
            for f in dataclasses.fields(cls)):
        raise TypeError(f'{cls!r} has __post_init__ or fields outside __init__')
    new = object.__new__
    names = tuple(f.name for f in dataclasses.fields(cls))

    def make(**fields: Any) -> T:
        if tuple(fields) != names:          # every field, in field order (as ``__dict__``)
            raise TypeError(f'{cls.__name__}: fields {tuple(fields)} are not {names}')
        obj = new(cls)
        obj.__dict__.update(fields)
        return obj

    make.__doc__ = f'{cls.__name__}(**fields) without the per-field __setattr__ (all fields).'
    return make
