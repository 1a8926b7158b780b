"""Moved to :mod:`portdock.world.imaging`; this name keeps the old imports working.

``portdock.imaging`` is the very module ``portdock.world.imaging`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .world import imaging as _module

sys.modules[__name__] = _module
