"""Moved to :mod:`portdock.learn.replay`; this name keeps the old imports working.

``portdock.replay`` is the very module ``portdock.learn.replay`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .learn import replay as _module

sys.modules[__name__] = _module
