"""``python -m trc_monitor.cli``: the same as the ``trc`` console script."""
import sys

from trc_monitor.cli import main

sys.exit(main())
