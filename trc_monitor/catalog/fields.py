"""Typed reads from one YAML mapping; every error names the file, the key path and the reason."""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from trc_monitor.base.errors import CatalogError
from trc_monitor.base.resources import load_yaml


class Fields:
    """A view of one mapping in a catalog file, at ``where`` (e.g. ``vehicles.isfahan``)."""

    def __init__(self, data: Any, *, path: Path, where: str, allowed: Iterable[str]) -> None:
        if not isinstance(data, Mapping):
            raise CatalogError(f'{path}: {where}: expected a mapping, got '
                               f'{type(data).__name__}')
        self.data, self.path, self.where = data, path, where
        unknown = sorted(str(k) for k in set(data) - set(allowed))
        if unknown:
            raise self.error(unknown[0], 'unknown key; known: ' + ', '.join(sorted(allowed)))

    def error(self, key: str, reason: str) -> CatalogError:
        """The :class:`CatalogError` for ``key`` of this mapping: file, key path and ``reason``."""
        return CatalogError(f'{self.path}: {self.where}.{key}: {reason}')

    def has(self, key: str) -> bool:
        """True when ``key`` is present and not null."""
        return self.data.get(key) is not None

    def raw(self, key: str) -> Any:
        """The value of ``key`` as it is in the file; missing keys are an error."""
        if key not in self.data:
            raise self.error(key, 'missing')
        return self.data[key]

    def number(self, key: str, *, minimum: float = 0.0, strict: bool = True) -> float:
        """A finite number at ``key``, > ``minimum`` (``strict``) or >= it.

        Parameters
        ----------
        key : str
            The key.
        minimum : float
            The lower bound.
        strict : bool
            Whether the bound itself is refused.

        Returns
        -------
        float
        """
        v = self.raw(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(key, f'{v!r} is not a finite number')
        if v < minimum or (strict and v == minimum):
            raise self.error(key, f'{v!r} must be {">" if strict else ">="} {minimum:g}')
        return float(v)

    def optional_number(self, key: str, *, minimum: float = 0.0,
                        strict: bool = True) -> float | None:
        """As :meth:`number`, or None when ``key`` is absent or null."""
        return self.number(key, minimum=minimum, strict=strict) if self.has(key) else None

    def text(self, key: str, default: str | None = None) -> str:
        """A non-empty string at ``key`` (``default``, if given, when the key is absent)."""
        if key not in self.data and default is not None:
            return default
        v = self.raw(key)
        if not isinstance(v, str) or not v.strip():
            raise self.error(key, f'{v!r} must be a non-empty string')
        return v

    def texts(self, key: str) -> tuple[str, ...]:
        """A list of strings at ``key`` (one string counts as a list of one; absent: empty)."""
        v = self.data.get(key, [])
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
            raise self.error(key, f'{v!r} must be a list of strings')
        return tuple(v)

    def mapping(self, key: str) -> Mapping[str, Any]:
        """A non-empty mapping at ``key``."""
        v = self.raw(key)
        if not isinstance(v, Mapping) or not v:
            raise self.error(key, f'expected a non-empty mapping, got {type(v).__name__}')
        return v

    def sequence(self, key: str) -> list[Any]:
        """A non-empty list at ``key``."""
        v = self.raw(key)
        if not isinstance(v, list) or not v:
            raise self.error(key, f'expected a non-empty list, got {type(v).__name__}')
        return v


def catalog_root(path: Path, key: str, extra: tuple[str, ...] = (),
                 schema_name: str | None = None) -> tuple[Mapping[str, Any], Fields]:
    """Load a catalog file; return its ``key`` mapping (name -> entry) and the top level."""
    want = f'trc_monitor/{schema_name or key}/1'
    data = load_yaml(path)
    root = Fields(data, path=path, where='(top)', allowed=('schema', key) + extra)
    schema = root.text('schema')
    if schema != want:
        raise root.error('schema', f'{schema!r} is not {want}')
    entries = root.mapping(key)
    for name in entries:
        if not isinstance(name, str) or not name.replace('_', '').replace('-', '').isalnum():
            raise root.error(key, f'entry name {name!r} must be letters, digits, _ or -')
    return entries, root
