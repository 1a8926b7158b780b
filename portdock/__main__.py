"""``python -m portdock``: see :mod:`portdock.cli`."""

import sys

from .cli import main

sys.exit(main())
