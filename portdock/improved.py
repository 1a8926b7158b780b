"""Moved to :mod:`portdock.learn.improved`; this name keeps the old imports working.

``portdock.improved`` is the very module ``portdock.learn.improved`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .learn import improved as _module

sys.modules[__name__] = _module
