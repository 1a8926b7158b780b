"""Moved to :mod:`portdock.learn.networks`; this name keeps the old imports working.

``portdock.networks`` is the very module ``portdock.learn.networks`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .learn import networks as _module

sys.modules[__name__] = _module
