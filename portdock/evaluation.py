"""Moved to :mod:`portdock.exact.evaluation`; this name keeps the old imports working.

``portdock.evaluation`` is the very module ``portdock.exact.evaluation`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .exact import evaluation as _module

sys.modules[__name__] = _module
