"""Deprecated: moved to :mod:`aseleaf.sweep.db` (this name works for one release)."""

import warnings

from .sweep.db import *  # noqa: F403
from .sweep.db import __all__  # noqa: F401

warnings.warn("aseleaf.sweep_db moved to aseleaf.sweep.db; import it from there",
              DeprecationWarning, stacklevel=2)
