"""The line catalog (``config/lines.yaml``): ordered segments of track with what the model needs.

A line is a list of segments, each a chainage interval ``[start_m, end_m)`` in metres with a track
system of the track catalog, an irregularity severity and an optional speed limit. The severity is
given in exactly one of three ways: a class (``severity: low``), the largest measured amplitude
(``max_amplitude_mm: 0.6``), or a measured profile file (``profile: file.csv`` with columns
``chainage_m`` and ``amplitude_mm``, relative to the catalog file; only the rows inside the segment
count). Segments may not overlap; a hole between two segments must be listed under ``gaps``.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trc_monitor.base.errors import CatalogError
from trc_monitor.base.interval import Interval
from trc_monitor.base.resources import cached_by_content, config_path
from trc_monitor.base.severity import (
    SEVERITIES,
    Severity,
    severity_from_amplitude,
    severity_from_class,
)
from trc_monitor.catalog.fields import Fields, catalog_root
from trc_monitor.catalog.tracks import TrackSystem, load_tracks

TOL_M = 1e-6
#: the line a monitor, a replay or a fleet runs on when nothing names one
DEFAULT_LINE = 'isfahan_line1'


@dataclass(frozen=True, kw_only=True)
class Segment:
    """One segment of a line: a chainage interval with its track, severity and speed limit.

    ``severity_source`` is ``'class'``, ``'max_amplitude_mm'`` or the path of the measured profile
    file the severity came from.
    """

    segment_id: str
    start_m: float
    end_m: float
    track: TrackSystem
    severity: Severity
    severity_source: str            # 'class', 'max_amplitude_mm' or the profile file
    speed_limit_kmh: float | None
    note: str

    @property
    def profile_path(self) -> Path | None:
        """The measured profile file the severity came from, if any."""
        if self.severity_source in ('class', 'max_amplitude_mm'):
            return None
        return Path(self.severity_source)

    @property
    def interval(self) -> Interval:
        """The segment as the comfort core's :class:`~trc_monitor.base.interval.Interval`."""
        return Interval(segment_id=self.segment_id, start_m=self.start_m, end_m=self.end_m)


@dataclass(frozen=True, kw_only=True)
class Gap:
    """A listed hole ``[start_m, end_m)`` between two adjacent segments, and why it is there."""

    start_m: float
    end_m: float
    reason: str


@dataclass(frozen=True, kw_only=True)
class Line:
    """A line of the catalog: its segments in increasing chainage and the gaps between them."""

    name: str
    description: str
    sources: tuple[str, ...]
    segments: tuple[Segment, ...]    # in increasing chainage
    gaps: tuple[Gap, ...]

    @property
    def start_m(self) -> float:
        """Chainage of the start of the first segment [m]."""
        return self.segments[0].start_m

    @property
    def end_m(self) -> float:
        """Chainage of the end of the last segment [m]."""
        return self.segments[-1].end_m

    def segment_at(self, chainage_m: float) -> Segment | None:
        """The segment holding ``chainage_m`` (start inclusive, end exclusive), or None."""
        for seg in self.segments:
            if seg.start_m <= chainage_m < seg.end_m:
                return seg
        return None

    def intervals(self) -> list[Interval]:
        """Every segment as an :class:`~trc_monitor.base.interval.Interval`, in order."""
        return [s.interval for s in self.segments]


_SEG_KEYS = ('id', 'start_m', 'end_m', 'track', 'severity', 'max_amplitude_mm', 'profile',
             'speed_limit_kmh', 'note')


def profile_max_amplitude_mm(path: Path, start_m: float, end_m: float) -> float:
    """Largest |amplitude| of a profile CSV (chainage_m, amplitude_mm) inside [start_m, end_m]."""
    try:
        with path.open(newline='', encoding='utf-8') as fh:
            rows = list(csv.reader(fh))
    except OSError as err:
        raise CatalogError(f'{path}: cannot read the profile: {err}') from err
    if not rows or [c.strip() for c in rows[0][:2]] != ['chainage_m', 'amplitude_mm']:
        raise CatalogError(f'{path}: the header must be chainage_m,amplitude_mm')
    inside = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or not ''.join(row).strip():
            continue
        try:
            x, a = float(row[0]), float(row[1])
        except (IndexError, ValueError) as err:
            raise CatalogError(f'{path}: line {lineno}: {row!r} is not two numbers') from err
        if not (math.isfinite(x) and math.isfinite(a)):
            raise CatalogError(f'{path}: line {lineno}: {row!r} is not finite')
        if start_m <= x <= end_m:
            inside.append(abs(a))
    if len(inside) < 2:
        raise CatalogError(f'{path}: {len(inside)} profile points inside {start_m:g}-{end_m:g} m;'
                           ' the profile must cover the segment')
    return max(inside)


def _severity(f: Fields, base: Path, start_m: float, end_m: float) -> tuple[Severity, str]:
    given = [k for k in ('severity', 'max_amplitude_mm', 'profile') if f.has(k)]
    if len(given) != 1:
        raise f.error('severity', 'give exactly one of severity, max_amplitude_mm, profile '
                      f'(got {", ".join(given) or "none"})')
    if given[0] == 'severity':
        name = f.text('severity')
        if name not in SEVERITIES:
            raise f.error('severity', f'{name!r} must be one of {", ".join(SEVERITIES)}')
        return severity_from_class(name), 'class'
    if given[0] == 'max_amplitude_mm':
        return (severity_from_amplitude(f.number('max_amplitude_mm', strict=False)),
                'max_amplitude_mm')
    prof = base / f.text('profile')
    return severity_from_amplitude(profile_max_amplitude_mm(prof, start_m, end_m)), str(prof)


def _segment(data: Any, path: Path, where: str, tracks: dict[str, TrackSystem]) -> Segment:
    f = Fields(data, path=path, where=where, allowed=_SEG_KEYS)
    seg_id = f.text('id') if isinstance(f.raw('id'), str) else str(f.raw('id'))
    start, end = f.number('start_m', minimum=-math.inf), f.number('end_m', minimum=-math.inf)
    if not end > start:
        raise f.error('end_m', f'{end!r} must be > start_m={start!r}')
    track = f.text('track')
    if track not in tracks:
        raise f.error('track', f'{track!r} is not in the track catalog; known: '
                      + ', '.join(sorted(tracks)))
    severity, source = _severity(f, path.parent, start, end)
    return Segment(segment_id=seg_id, start_m=start, end_m=end, track=tracks[track],
                   severity=severity, severity_source=source,
                   speed_limit_kmh=f.optional_number('speed_limit_kmh'),
                   note=f.text('note') if f.has('note') else '')


def _check_layout(f: Fields, segments: list[Segment], gaps: list[Gap]) -> None:
    ids = [s.segment_id for s in segments]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise f.error('segments', f'segment id {dup[0]!r} appears more than once')
    segments.sort(key=lambda s: s.start_m)
    for a, b in zip(segments, segments[1:]):
        if b.start_m < a.end_m - TOL_M:
            raise f.error('segments', f'{a.segment_id!r} ({a.start_m:g}-{a.end_m:g} m) overlaps '
                          f'{b.segment_id!r} ({b.start_m:g}-{b.end_m:g} m)')
        if b.start_m > a.end_m + TOL_M and not any(
                abs(g.start_m - a.end_m) <= TOL_M and abs(g.end_m - b.start_m) <= TOL_M
                for g in gaps):
            raise f.error('gaps', f'the hole {a.end_m:g}-{b.start_m:g} m between '
                          f'{a.segment_id!r} and {b.segment_id!r} is not listed as a gap')
    for g in gaps:
        if not any(abs(g.start_m - a.end_m) <= TOL_M and abs(g.end_m - b.start_m) <= TOL_M
                   for a, b in zip(segments, segments[1:])):
            raise f.error('gaps', f'gap {g.start_m:g}-{g.end_m:g} m is not a hole between two '
                          'adjacent segments')


def load_lines(path: Path | None = None, tracks_path: Path | None = None) -> dict[str, Line]:
    """Read and validate the line catalog against the track catalog.

    Validated once per process while the bytes of the line and track catalogs and of the
    profile files they name stay the same (:func:`~trc_monitor.base.resources.cached_by_content`:
    a fleet worker asks for its line once per bag); every call gets its own dict of the
    (frozen) lines.
    """
    p = path if path is not None else config_path('lines.yaml')
    tp = tracks_path if tracks_path is not None else config_path('tracks.yaml')

    def build() -> tuple[dict[str, Line], list[Path]]:
        lines = _read_lines(p, tp)
        profiles = {s.profile_path for ln in lines.values() for s in ln.segments}
        return lines, [p, tp, *sorted(q for q in profiles if q is not None)]

    return dict(cached_by_content(('lines', str(p), str(tp)), [p, tp], build))


def _read_lines(p: Path, tracks_path: Path) -> dict[str, Line]:
    tracks = dict(load_tracks(tracks_path).tracks)
    out = {}
    for name, entry in catalog_root(p, 'lines')[0].items():
        where = f'lines.{name}'
        f = Fields(entry, path=p, where=where,
                   allowed=('description', 'sources', 'segments', 'gaps'))
        segments = [_segment(s, p, f'{where}.segments[{i}]', tracks)
                    for i, s in enumerate(f.sequence('segments'))]
        gaps = []
        for i, g in enumerate(f.data.get('gaps') or []):
            gf = Fields(g, path=p, where=f'{where}.gaps[{i}]',
                        allowed=('start_m', 'end_m', 'reason'))
            gaps.append(Gap(start_m=gf.number('start_m', minimum=-math.inf),
                            end_m=gf.number('end_m', minimum=-math.inf),
                            reason=gf.text('reason')))
        _check_layout(f, segments, gaps)
        out[name] = Line(name=name, description=f.text('description'),
                         sources=f.texts('sources'), segments=tuple(segments), gaps=tuple(gaps))
    return out


def get_line(name: str, path: Path | None = None) -> Line:
    """One line of the catalog by name (the shipped catalog by default).

    Raises
    ------
    CatalogError
        When there is no such line; the message lists the names there are.
    """
    lines = load_lines(path)
    if name not in lines:
        raise CatalogError(f'line {name!r} is not in the catalog; known: '
                           + ', '.join(sorted(lines)))
    return lines[name]
