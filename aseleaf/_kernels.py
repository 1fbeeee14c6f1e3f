"""Deprecated: moved to :mod:`aseleaf.kernels` (this name works for one release)."""

import importlib as _importlib
import warnings

from .kernels import *  # noqa: F403
from .kernels import __all__  # noqa: F401

warnings.warn("aseleaf._kernels moved to aseleaf.kernels (grid, stencil, nearest_image, "
              "arrays); import it from there", DeprecationWarning, stacklevel=2)

#: the old module's private names -> (their module in aseleaf.kernels, their name there)
_MOVED = {"_atom": ("nearest_image", "atom_sums"), "_put": ("grid", "_put"),
          **{n: ("stencil", n) for n in (
              "_bits", "_float", "_by_row", "_by_bond", "_mx", "_max9", "_keep_max",
              "_cols9_row", "_cols9_bond", "_cols3_row", "_cols3_bond", "_load_row",
              "_row_setup", "_row", "_seam_virial")}}


def __getattr__(name: str):
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module, new = _MOVED[name]
    return getattr(_importlib.import_module(f"aseleaf.kernels.{module}"), new)
