"""Deprecated: moved to :mod:`aseleaf.flower.cylinder_grid` (this name works for one release)."""

import warnings

from .flower.cylinder_grid import *  # noqa: F403
from .flower.cylinder_grid import __all__  # noqa: F401

warnings.warn("aseleaf.cylinder_grid moved to aseleaf.flower.cylinder_grid; import it from there",
              DeprecationWarning, stacklevel=2)
