"""Moved to :mod:`portdock.learn.pbt`; this name keeps the old imports working.

``portdock.pbt`` is the very module ``portdock.learn.pbt`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .learn import pbt as _module

sys.modules[__name__] = _module
