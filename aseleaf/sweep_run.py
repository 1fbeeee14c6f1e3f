"""Deprecated: moved to :mod:`aseleaf.sweep.run` and :mod:`aseleaf.sweep.point`.

This name works for one release.
"""

import warnings

from .sweep.point import *  # noqa: F403
from .sweep.point import __all__ as _point
from .sweep.run import *  # noqa: F403
from .sweep.run import __all__ as _run

__all__ = [*_run, *_point]

warnings.warn("aseleaf.sweep_run moved to aseleaf.sweep.run (run_point and measures to "
              "aseleaf.sweep.point); import it from there", DeprecationWarning, stacklevel=2)
