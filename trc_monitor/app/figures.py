"""The one entry to matplotlib for every figure of the package: labels are plain text.

Vehicle ids, run ids, segment ids, track labels and line names come from data (bags, sidecars,
grids, catalogs). Matplotlib would parse a text with two ``$`` as mathtext and fail on
``$\\foo$`` after all the work was done, so mathtext parsing is switched off
(``text.parse_math``) for the figures drawn through :func:`pyplot`: every title, axis label,
tick label and legend entry is drawn as the characters it holds.
"""
from __future__ import annotations

from typing import Any


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend, with mathtext parsing off."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    plt.rcParams['text.parse_math'] = False
    return plt
