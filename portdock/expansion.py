"""Moved to :mod:`portdock.world.expansion`; this name keeps the old imports working.

``portdock.expansion`` is the very module ``portdock.world.expansion`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .world import expansion as _module

sys.modules[__name__] = _module
