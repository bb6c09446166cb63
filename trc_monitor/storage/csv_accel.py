"""Acceleration records as CSV: a header, a time column in s, an acceleration column in m/s^2."""
from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import NDArray

from trc_monitor.base.errors import InputError
from trc_monitor.base.limits import (
    CSV_MAX_ABS_ACCEL_MPS2,
    CSV_MAX_ABS_TIME_S,
    CSV_MAX_LINE_CHARS,
    CSV_MAX_ROWS,
)


@dataclass(frozen=True, kw_only=True, eq=False)
class AccelRecord:
    """A record read from a file: stamps in integer ns and acceleration in m/s^2."""

    path: Path
    time_column: str
    accel_column: str
    t_ns: NDArray[np.int64]
    accel_mps2: NDArray[np.float64]

    def median_rate_hz(self) -> float:
        """The sample rate implied by the median sample interval."""
        return 1e9 / float(np.median(np.diff(self.t_ns)))


def _lines(p: Path, fh: IO[str]) -> Iterator[tuple[int, str]]:
    """Numbered lines, each read with a bound: a longer line, or bytes that are not UTF-8, stop
    reading with one error naming the line (a file without newlines is never read whole)."""
    n = 0
    while True:
        n += 1
        try:
            line = fh.readline(CSV_MAX_LINE_CHARS + 1)
        except UnicodeDecodeError as err:
            raise InputError(f'{p}: near line {n}: not UTF-8 text ({err.reason} at byte '
                             f'{err.start} of a block)') from err
        if not line:
            return
        if len(line) > CSV_MAX_LINE_CHARS:
            raise InputError(f'{p}: line {n} is longer than {CSV_MAX_LINE_CHARS} characters')
        if n > CSV_MAX_ROWS + 1:
            raise InputError(f'{p}: more than {CSV_MAX_ROWS} rows')
        yield n, line


def _row(p: Path, n: int, line: str) -> list[str]:
    try:
        return next(csv.reader([line]), [])
    except csv.Error as err:
        raise InputError(f'{p}: line {n}: not a CSV row: {err}') from err


def read_accel_csv(path: str | Path, *, time_column: str | None = None,
                   accel_column: str | None = None) -> AccelRecord:
    """Read a CSV of time (s) and acceleration (m/s^2); default columns: the first and second.

    Raises :class:`InputError` naming the file, the row and the value for a missing file, a
    missing column, a value that is not a finite number, or a time that does not increase.
    """
    p = Path(path)
    try:
        fh = p.open(newline='', encoding='utf-8')
    except OSError as err:
        raise InputError(f'{p}: cannot open: {err.strerror or err}') from err
    with fh:
        lines = ((n, line) for n, line in _lines(p, fh)
                 if line.strip() and not line.lstrip().startswith('#'))
        first = next(lines, None)
        if first is None:
            raise InputError(f'{p}: the file is empty')
        header = [h.strip() for h in _row(p, first[0], first[1])]
        if not header:
            raise InputError(f'{p}: line {first[0]}: an empty header')
        tcol = time_column if time_column is not None else header[0]
        if accel_column is not None:
            acol = accel_column
        elif len(header) >= 2:
            acol = header[1]
        else:
            raise InputError(f'{p}: needs a time and an acceleration column, header has '
                             f'{header!r}')
        for name in (tcol, acol):
            if name not in header:
                raise InputError(f'{p}: no column {name!r}; columns are {", ".join(header)}')
        ti, ai = header.index(tcol), header.index(acol)
        ts: list[float] = []
        xs: list[float] = []
        line_no: list[int] = []
        for n, line in lines:
            row = _row(p, n, line)
            try:
                tv, xv = float(row[ti]), float(row[ai])
            except (IndexError, ValueError) as err:
                raise InputError(f'{p}: line {n}: cannot read {tcol!r}/{acol!r} from {row!r}') \
                    from err
            if not (math.isfinite(tv) and math.isfinite(xv)):
                raise InputError(f'{p}: line {n}: {tcol}={row[ti].strip()!r}, '
                                 f'{acol}={row[ai].strip()!r} is not finite')
            if abs(tv) > CSV_MAX_ABS_TIME_S:
                raise InputError(f'{p}: line {n}: {tcol}={row[ti].strip()!r} s is beyond '
                                 f'+-{CSV_MAX_ABS_TIME_S:g} s')
            if abs(xv) > CSV_MAX_ABS_ACCEL_MPS2:
                raise InputError(f'{p}: line {n}: {acol}={row[ai].strip()!r} m/s^2 is beyond '
                                 f'+-{CSV_MAX_ABS_ACCEL_MPS2:g} m/s^2 (200 g; a unit other '
                                 'than m/s^2?)')
            ts.append(tv)
            xs.append(xv)
            line_no.append(n)
    t = np.round(np.asarray(ts) * 1e9).astype(np.int64)
    if t.size >= 2:
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            k = int(bad[0])
            raise InputError(f'{p}: line {line_no[k + 1]}: time {ts[k + 1]!r} s does not '
                             f'increase after {ts[k]!r} s')
    return AccelRecord(path=p, time_column=tcol, accel_column=acol, t_ns=t,
                       accel_mps2=np.asarray(xs))
