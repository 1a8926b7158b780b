"""Moved to :mod:`portdock.learn.stacked_replay`; this name keeps the old imports working.

``portdock.stacked_replay`` is the very module ``portdock.learn.stacked_replay`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .learn import stacked_replay as _module

sys.modules[__name__] = _module
