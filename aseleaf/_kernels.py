"""Deprecated: moved to :mod:`aseleaf.kernels` (this name works for one release)."""

import warnings

from .kernels import *  # noqa: F403
from .kernels import __all__  # noqa: F401

warnings.warn("aseleaf._kernels moved to aseleaf.kernels (grid, stencil, nearest_image, "
              "arrays); import it from there", DeprecationWarning, stacklevel=2)
