"""Deprecated: moved to :mod:`aseleaf.flower.rim` (this name works for one release)."""

import warnings

from .flower.rim import *  # noqa: F403
from .flower.rim import __all__  # noqa: F401

warnings.warn("aseleaf.rim moved to aseleaf.flower.rim; import it from there",
              DeprecationWarning, stacklevel=2)
