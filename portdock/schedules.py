"""Moved to :mod:`portdock.learn.schedules`; this name keeps the old imports working.

``portdock.schedules`` is the very module ``portdock.learn.schedules`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .learn import schedules as _module

sys.modules[__name__] = _module
