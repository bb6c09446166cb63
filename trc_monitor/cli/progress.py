"""A one-line progress bar with an ETA, on stderr (``trc simulate``, ``trc study``)."""
from __future__ import annotations

import sys
import time


class Progress:
    """A one-line progress bar with an ETA on stderr."""

    def __init__(self, label: str = 'simulate') -> None:
        self.t0 = time.monotonic()
        self.open = False
        self.label = label
        self.base: int | None = None     # work already done when the bar started (a resume)

    def close(self) -> None:
        """End the bar's line (after an error, so the error starts a line of its own)."""
        if self.open:
            print(file=sys.stderr)
            self.open = False

    def __call__(self, done: int, total: int, what: str) -> None:
        frac = done / total if total else 1.0
        if self.base is None:
            self.base = done
        el = time.monotonic() - self.t0
        now = done - self.base                  # the ETA counts only this run's work
        eta = el * (total - done) / now if now > 0 else float('nan')
        bar = '#' * int(30 * frac)
        eta_s = f'{eta:5.0f} s' if eta == eta else '    ?'
        print(f'\r{self.label} [{bar:<30}] {done}/{total} ETA {eta_s}  {what:<24}', end='',
              file=sys.stderr, flush=True)
        self.open = True
        if done == total:
            self.close()
