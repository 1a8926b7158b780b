"""Moved to :mod:`portdock.world.wind`; this name keeps the old imports working.

``portdock.wind`` is the very module ``portdock.world.wind`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .world import wind as _module

sys.modules[__name__] = _module
