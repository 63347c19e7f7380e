"""``python -m planner.cli``: the ``cleanplan`` console script."""

import sys

from . import main

sys.exit(main())
