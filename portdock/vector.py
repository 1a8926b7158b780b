"""Moved to :mod:`portdock.world.vector`; this name keeps the old imports working.

``portdock.vector`` is the very module ``portdock.world.vector`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .world import vector as _module

sys.modules[__name__] = _module
