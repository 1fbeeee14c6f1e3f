"""Deprecated: moved to :mod:`aseleaf.optimize.registry` (this name works for one release)."""

import warnings

from .optimize.registry import *  # noqa: F403
from .optimize.registry import __all__  # noqa: F401

warnings.warn("aseleaf.optimizers moved to aseleaf.optimize.registry; import it from there",
              DeprecationWarning, stacklevel=2)
