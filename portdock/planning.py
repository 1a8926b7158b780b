"""Moved to :mod:`portdock.exact.planning`; this name keeps the old imports working.

``portdock.planning`` is the very module ``portdock.exact.planning`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .exact import planning as _module

sys.modules[__name__] = _module
