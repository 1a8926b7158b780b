"""Moved to :mod:`portdock.learn.checkpoint`; this name keeps the old imports working.

``portdock.checkpoint`` is the very module ``portdock.learn.checkpoint`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .learn import checkpoint as _module

sys.modules[__name__] = _module
