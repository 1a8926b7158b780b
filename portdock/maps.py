"""Moved to :mod:`portdock.world.maps`; this name keeps the old imports working.

``portdock.maps`` is the very module ``portdock.world.maps`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .world import maps as _module

sys.modules[__name__] = _module
