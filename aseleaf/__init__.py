"""aseleaf: shapes of thin sheets with an imposed metric (M. Marder, "The Shape of
the Edge of a Leaf"), as ASE Atoms relaxed under a Numba-backed calculator."""

import os as _os

# Numba's OpenMP workers spin between parallel regions by default; between two
# force calls an ASE optimizer runs serial Python/NumPy, and spinning workers
# steal its core (measured on 2 cores: 17 ms per FIRE step against 2.5 ms with
# passive waiting, 4,800-atom strip). Set before Numba loads OpenMP.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from . import (
    analytic,
    contact,
    continuum,
    elastica,
    flower,
    hessian,
    mesh,
    metric,
    plots,
    stability,
    starts,
)
from .calculator import LeafCalculator
from .errors import InputError, RelaxDiverged
from .io import load
from .lattice import SheetSpec
from .relax import RelaxResult, relax
from .sheet import cylinder, strip

__version__ = "0.1.0"

__all__ = [
    "analytic", "contact", "continuum", "elastica", "flower", "hessian", "mesh", "metric",
    "plots", "stability", "starts",
    "LeafCalculator", "InputError", "RelaxDiverged", "SheetSpec", "strip", "cylinder", "relax",
    "RelaxResult", "load",
]
