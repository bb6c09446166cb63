"""The one sanitising rule for numbers leaving the monitor: no NaN or inf in any output.

* Report rows (``trc replay --json`` / ``--csv``, the fleet Parquet): a number that is not finite
  becomes ``None`` (JSON ``null``, an empty CSV field, a Parquet null), and a W_z that is not
  finite makes its record invalid.
* Messages (ComfortIndex, SegmentComfort, ComfortAlert): a value that is unknown or not finite is
  :data:`NO_VALUE` (-1.0), never NaN. The quantities it stands in for (W_z, C_c, speed
  magnitudes, predictions) are never negative, so -1.0 cannot be mistaken for a measurement;
  the valid flags say the same. Signed quantities (chainage, deviations) use
  :data:`NO_SIGNED_VALUE` (0.0) and are to be read only when their flags say so.
* Text (alert texts, diagnostics): numbers with bounded precision (:func:`bounded`).
"""
from __future__ import annotations

import math
from typing import Any

NO_VALUE = -1.0
NO_SIGNED_VALUE = 0.0


def finite_or_none(v: Any) -> Any:
    """``v`` as a plain Python value; a float that is NaN or inf becomes None."""
    if hasattr(v, 'item') and hasattr(v, 'dtype'):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def clean(v: Any) -> Any:
    """:func:`finite_or_none` applied through dicts, lists and tuples."""
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [clean(x) for x in v]
    return finite_or_none(v)


def msg_value(v: float | None, missing: float = NO_VALUE) -> float:
    """A message field: ``missing`` for None, NaN or inf, else the float."""
    if v is None:
        return missing
    f = float(v)
    return f if math.isfinite(f) else missing


def bounded(x: float, digits: int = 3) -> str:
    """A number as text of bounded length: ``digits`` decimals below 1e6, else scientific;
    'nan' / 'inf' spelled out (never a 200-digit number)."""
    x = float(x)
    if not math.isfinite(x):
        return 'nan' if math.isnan(x) else ('inf' if x > 0 else '-inf')
    return f'{x:.{digits}f}' if abs(x) < 1e6 else f'{x:.{digits}e}'
