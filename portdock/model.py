"""Moved to :mod:`portdock.world.model`; this name keeps the old imports working.

``portdock.model`` is the very module ``portdock.world.model`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .world import model as _module

sys.modules[__name__] = _module
