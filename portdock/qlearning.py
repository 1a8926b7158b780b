"""Moved to :mod:`portdock.learn.qlearning`; this name keeps the old imports working.

``portdock.qlearning`` is the very module ``portdock.learn.qlearning`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .learn import qlearning as _module

sys.modules[__name__] = _module
