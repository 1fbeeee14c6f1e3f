"""aseleaf: shapes of thin sheets with an imposed metric (M. Marder, "The Shape of
the Edge of a Leaf"), as ASE Atoms relaxed under a Numba-backed calculator.

The names below load on first use (PEP 562), so ``import aseleaf`` and the
``aseleaf`` command start in milliseconds: NumPy, SciPy, ASE and Numba are
imported inside :func:`aseleaf.cli.main`, where Ctrl-C is one line and exit
130, not during the import of the package (measured: 1.0 s eagerly).
"""

import importlib as _importlib
import os as _os
import sys as _sys
import types as _types

# Numba's OpenMP workers spin between parallel regions by default; between two
# force calls an ASE optimizer runs serial Python/NumPy, and spinning workers
# steal its core (measured on 2 cores: 17 ms per FIRE step against 2.5 ms with
# passive waiting, 4,800-atom strip). Set before Numba loads OpenMP.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"

#: public name -> the module that defines it
_NAMES = {"LeafCalculator": "calculator", "InputError": "errors", "RelaxDiverged": "errors",
          "load": "loading", "SheetSpec": "lattice", "RelaxResult": "relax", "relax": "relax",
          "cylinder": "sheet", "strip": "sheet", "LeafLBFGS": "optimize",
          "LeafNewton": "optimize.newton"}

__all__ = [
    "analytic", "contact", "continuum", "elastica", "flower", "hessian", "mesh", "metric",
    "plots", "stability", "starts",
    "LeafCalculator", "InputError", "RelaxDiverged", "SheetSpec", "strip", "cylinder", "relax",
    "RelaxResult", "load", "LeafLBFGS", "LeafNewton",
]


class _Package(_types.ModuleType):
    """Importing the submodule ``aseleaf.relax`` must not hide the function ``aseleaf.relax``
    (the import system sets a package's attribute to each submodule it loads)."""

    def __setattr__(self, name, value):
        if not (name in _NAMES and isinstance(value, _types.ModuleType)):
            super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package


def __getattr__(name: str):
    if name in _NAMES:
        value = getattr(_importlib.import_module(f"{__name__}.{_NAMES[name]}"), name)
    else:  # a submodule: aseleaf.metric, aseleaf.sheet, ...
        try:
            value = _importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
