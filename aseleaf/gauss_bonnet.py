"""Deprecated: moved to :mod:`aseleaf.flower.gauss_bonnet` (this name works for one release)."""

import warnings

from .flower.gauss_bonnet import *  # noqa: F403
from .flower.gauss_bonnet import __all__  # noqa: F401

warnings.warn("aseleaf.gauss_bonnet moved to aseleaf.flower.gauss_bonnet; import it from there",
              DeprecationWarning, stacklevel=2)
