"""Acceleration records as CSV: a header, a time column in s, an acceleration column in m/s^2."""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from trc_monitor.errors import InputError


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
        lines = ((n, line) for n, line in enumerate(fh, start=1)
                 if line.strip() and not line.lstrip().startswith('#'))
        first = next(lines, None)
        if first is None:
            raise InputError(f'{p}: the file is empty')
        header = [h.strip() for h in next(csv.reader([first[1]]))]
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
            row = next(csv.reader([line]))
            try:
                tv, xv = float(row[ti]), float(row[ai])
            except (IndexError, ValueError) as err:
                raise InputError(f'{p}: line {n}: cannot read {tcol!r}/{acol!r} from {row!r}') \
                    from err
            if not (math.isfinite(tv) and math.isfinite(xv)):
                raise InputError(f'{p}: line {n}: {tcol}={row[ti].strip()!r}, '
                                 f'{acol}={row[ai].strip()!r} is not finite')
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
