"""Deprecated: moved to :mod:`aseleaf.flower.buckle` (this name works for one release)."""

import warnings

from .flower.buckle import *  # noqa: F403
from .flower.buckle import __all__  # noqa: F401

warnings.warn("aseleaf.buckle moved to aseleaf.flower.buckle; import it from there",
              DeprecationWarning, stacklevel=2)
