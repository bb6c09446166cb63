"""Where the shipped configuration and sample bags live, installed or in a checkout.

Looked up in order: ``$TRC_MONITOR_CONFIG`` (a folder, configuration only), the checkout's
``config/`` (``bags/``) beside the package, then ``share/trc_monitor/config`` (``.../bags``)
under the Python prefix and under every ``AMENT_PREFIX_PATH`` entry (where ``pip install .`` and
colcon put ``data_files``).
"""
from __future__ import annotations

import os
import pickle
import stat
import sys
import threading
from collections.abc import Callable, Hashable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml

from trc_monitor.base.errors import CatalogError, TrcError

PACKAGE = 'trc_monitor'
#: the checkout the package was imported from (its config/ and bags/ beside it)
CHECKOUT = Path(__file__).resolve().parents[2]


def share_dirs(kind: str) -> list[Path]:
    """Candidate folders of the shipped ``kind`` (``'config'``, ``'bags'``), most specific first.

    The checkout's ``kind/`` beside the package, then ``share/trc_monitor/kind`` under the
    Python prefix and under every ``AMENT_PREFIX_PATH`` entry.
    """
    out = [CHECKOUT / kind]
    prefixes = [sys.prefix] + [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(
        os.pathsep) if p]
    out += [Path(p) / 'share' / PACKAGE / kind for p in prefixes]
    return out


def config_dirs() -> list[Path]:
    """Candidate configuration folders, most specific first (``$TRC_MONITOR_CONFIG`` first)."""
    env = os.environ.get('TRC_MONITOR_CONFIG')
    return ([Path(env)] if env else []) + share_dirs('config')


def config_path(name: str) -> Path:
    """The first existing ``name`` in :func:`config_dirs`."""
    for d in config_dirs():
        if (d / name).is_file():
            return d / name
    raise CatalogError(f'config file {name!r} not found in: '
                       + ', '.join(str(d) for d in config_dirs()))


def sample_bag(name: str) -> Path:
    """The shipped sample recording ``name`` (a folder of ``bags/``, checkout or install)."""
    for d in share_dirs('bags'):
        if (d / name / 'metadata.yaml').is_file():
            return d / name
    raise CatalogError(f'sample bag {name!r} not found in: '
                       + ', '.join(str(d) for d in share_dirs('bags')))


#: bounds of every YAML file the project reads (docs/reliability.md, "The YAML loader")
YAML_MAX_BYTES = 8 << 20          # 8 MiB: the largest shipped catalog is a few kB
YAML_MAX_ALIASES = 1000           # alias (``*name``) events in one file
YAML_MAX_NODES = 1_000_000        # nodes of the document with every alias expanded


#: libyaml's parser and composer (C) with PyYAML's safe constructor and resolver, where PyYAML
#: was built with libyaml (its wheels are); else PyYAML's own, the same documents in Python
_SafeLoader: Any = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def _expanded_nodes(root: yaml.Node) -> int:
    """Nodes of the document with aliases expanded (a shared node counts at every use).

    The aliases are counted here too: an alias is the only way a composed node is met again,
    so every use of a node after its first is one alias (:data:`YAML_MAX_ALIASES`).
    """
    sizes: dict[int, int] = {}
    busy: set[int] = set()
    aliases = 0

    def size(node: yaml.Node) -> int:
        nonlocal aliases
        key = id(node)
        if key in sizes:
            aliases += 1
            if aliases > YAML_MAX_ALIASES:
                raise yaml.YAMLError(f'more than {YAML_MAX_ALIASES} aliases')
            return sizes[key]
        if key in busy:
            raise yaml.YAMLError('a recursive alias (a node that contains itself)')
        busy.add(key)
        n = 1
        if isinstance(node, yaml.SequenceNode):
            n += sum(size(c) for c in node.value)
        elif isinstance(node, yaml.MappingNode):
            n += sum(size(k) + size(v) for k, v in node.value)
        busy.discard(key)
        if n > YAML_MAX_NODES:
            raise yaml.YAMLError(f'more than {YAML_MAX_NODES} nodes once aliases are expanded')
        sizes[key] = n
        return n

    return size(root)


#: a JSON input (prediction table, refit model): the largest a simulation writes is ~100 kB
JSON_MAX_BYTES = 64 << 20


def read_bounded_text(path: Path, limit: int, *, error: type[TrcError] = CatalogError) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes, checked before reading."""
    path = Path(path)
    try:
        st = path.stat()
        if not stat.S_ISREG(st.st_mode):
            raise error(f'{path}: not a regular file')
        if st.st_size > limit:
            raise error(f'{path}: {st.st_size} bytes is more than the limit of {limit} bytes')
        with path.open('rb') as fh:
            raw = fh.read(limit + 1)
        if len(raw) > limit:
            raise error(f'{path}: more than the limit of {limit} bytes')
        return raw.decode('utf-8')
    except OSError as err:
        raise error(f'{path}: cannot read: {err.strerror or err}') from err
    except UnicodeDecodeError as err:
        raise error(f'{path}: not UTF-8 text: {err}') from err


def _one_line(err: BaseException) -> str:
    """A YAML error in one line: the problem and where (PyYAML's text spans several)."""
    if isinstance(err, yaml.MarkedYAMLError) and err.problem_mark is not None:
        m = err.problem_mark
        return f'{err.problem} (line {m.line + 1}, column {m.column + 1})'
    return ' '.join(str(err).split())


#: parsed YAML documents by their text (see :func:`load_yaml`): at most this many, each of at
#: most :data:`YAML_CACHE_MAX_BYTES` of text
YAML_CACHE_ENTRIES = 32
YAML_CACHE_MAX_BYTES = 256 << 10
_parsed: dict[str, bytes] = {}
_parsed_lock = threading.Lock()


def load_yaml(path: Path, *, error: type[TrcError] = CatalogError) -> Any:
    """Read one YAML file with the one bounded safe loader of the project; errors name the file.

    Safe tags only (no Python objects), a regular file of at most :data:`YAML_MAX_BYTES`
    (checked before it is read), at most :data:`YAML_MAX_ALIASES` aliases and
    :data:`YAML_MAX_NODES` nodes with the aliases expanded ("billion laughs"). Every failure is
    one ``error`` (a :class:`~trc_monitor.base.errors.TrcError`) naming the file.

    The file is read on every call; a text parsed before in this process (the catalogs, read
    again for every bag of a fleet worker) is answered from a cache keyed by the text itself,
    so a changed file is always parsed again. Each call returns a fresh copy (unpickled), so a
    caller may change what it gets.
    """
    text = read_bounded_text(path, YAML_MAX_BYTES, error=error)
    with _parsed_lock:
        hit = _parsed.pop(text, None)
        if hit is not None:
            _parsed[text] = hit                         # the most recently used, last
    if hit is not None:
        return pickle.loads(hit)
    data = _parse_yaml(path, text, error)
    if len(text) <= YAML_CACHE_MAX_BYTES:
        blob = pickle.dumps(data, protocol=pickle.HIGHEST_PROTOCOL)
        with _parsed_lock:
            while len(_parsed) >= YAML_CACHE_ENTRIES:
                del _parsed[next(iter(_parsed))]        # the least recently used
            _parsed[text] = blob
    return data


def _parse_yaml(path: Path, text: str, error: type[TrcError]) -> Any:
    try:
        loader = _SafeLoader(text)          # the reader checks the characters here
    except yaml.YAMLError as err:
        raise error(f'{path}: not valid YAML: {_one_line(err)}') from err
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_nodes(node)
        return loader.construct_document(node)
    except (yaml.YAMLError, RecursionError) as err:
        raise error(f'{path}: not valid YAML: {_one_line(err)}') from err
    finally:
        loader.dispose()


T = TypeVar('T')

#: validated catalogs kept by :func:`cached_by_content`: at most this many, each with the bytes
#: of the files it was built from (catalogs of a few kB each)
BUILT_CACHE_ENTRIES = 16
_built: dict[Hashable, tuple[Any, tuple[tuple[Path, bytes], ...]]] = {}


def _file_bytes(path: Path, limit: int) -> bytes | None:
    """The bytes of ``path`` (at most ``limit + 1``: enough to see a file grown), or None."""
    try:
        with open(path, 'rb') as fh:
            return fh.read(limit + 1)
    except OSError:
        return None


def cached_by_content(key: Hashable, inputs: Sequence[Path],
                      build: Callable[[], tuple[T, Sequence[Path]]]) -> T:
    """``build()``'s value, built once per process while the files it came from keep their bytes.

    ``key`` names what is built from what (the loader and its resolved paths); ``inputs`` are
    the files known before building (read here first); ``build`` returns the value and every
    file it read (``inputs`` and any it found named in them, such as a line's profile files).
    A later call with the same key reads those files again and compares their bytes with the
    ones kept: all equal (the content, not a size or an mtime), the kept value is returned;
    any difference, or a file that cannot be read, builds again. The value is shared by the
    callers, so it must be immutable (frozen dataclasses, tuples) or copied by the caller. An
    error of ``build`` is raised and nothing is kept; so is a value whose ``inputs`` changed
    while it was built.
    """
    with _parsed_lock:
        hit = _built.get(key)
    if hit is not None and all(_file_bytes(p, len(b)) == b for p, b in hit[1]):
        return hit[0]
    before = [_file_bytes(p, YAML_MAX_BYTES) for p in inputs]
    value, files = build()
    seen = {p: _file_bytes(p, YAML_MAX_BYTES) for p in [*inputs, *files]}
    if all(seen[p] == b for p, b in zip(inputs, before)) and None not in seen.values():
        kept = tuple((p, b) for p, b in seen.items() if b is not None)
        with _parsed_lock:
            _built.pop(key, None)
            while len(_built) >= BUILT_CACHE_ENTRIES:
                del _built[next(iter(_built))]          # the oldest
            _built[key] = (value, kept)
    return value


COMFORT_KEYS = ('window_s', 'hop_s', 'max_gap_s', 'restart_gap_s', 'reorder_s')


def comfort_defaults(path: Path | None = None) -> dict[str, float]:
    """The comfort core defaults of ``config/comfort.yaml``, validated as numbers."""
    p = path if path is not None else config_path('comfort.yaml')
    data = load_yaml(p)
    if not isinstance(data, dict):
        raise CatalogError(f'{p}: expected a mapping of settings, got {type(data).__name__}')
    unknown = sorted(set(data) - set(COMFORT_KEYS))
    if unknown:
        raise CatalogError(f'{p}: unknown key {unknown[0]!r}; known: {", ".join(COMFORT_KEYS)}')
    out = {}
    for k, v in data.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise CatalogError(f'{p}: key {k!r}: {v!r} is not a number')
        out[k] = float(v)
    missing = [k for k in COMFORT_KEYS if k not in data]
    if missing:
        raise CatalogError(f'{p}: missing key {missing[0]!r}')
    return out
