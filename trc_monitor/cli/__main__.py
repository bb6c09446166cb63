"""``python -m trc_monitor.cli``: the same as the ``trc`` console script."""
import sys

from trc_monitor.cli import console

sys.exit(console())
