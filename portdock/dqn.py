"""Moved to :mod:`portdock.learn.dqn`; this name keeps the old imports working.

``portdock.dqn`` is the very module ``portdock.learn.dqn`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .learn import dqn as _module

sys.modules[__name__] = _module
