"""Moved to :mod:`portdock.route.routes`; this name keeps the old imports working.

``portdock.routes`` is the very module ``portdock.route.routes`` (one object, so every name,
and any attribute a test patches, is shared).
"""

import sys

from .route import routes as _module

sys.modules[__name__] = _module
