"""Moved to :mod:`portdock.world.env`; this name keeps the old imports working.

``portdock.env`` is the very module ``portdock.world.env`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .world import env as _module

sys.modules[__name__] = _module
