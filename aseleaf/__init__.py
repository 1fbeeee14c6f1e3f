"""aseleaf: shapes of thin sheets with an imposed metric (M. Marder, "The Shape of
the Edge of a Leaf"), as ASE Atoms relaxed under a Numba-backed calculator."""

from . import metric
from .calculator import LeafCalculator
from .errors import InputError
from .io import load
from .lattice import SheetSpec, cylinder, strip
from .relax import RelaxResult, relax

__version__ = "0.1.0"

__all__ = ["metric", "LeafCalculator", "InputError", "SheetSpec", "strip", "cylinder", "relax", "RelaxResult", "load"]
