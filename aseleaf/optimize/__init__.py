"""aseleaf's own ASE optimizers, each step one energy and force call.

* :mod:`aseleaf.optimize.registry` — :data:`OPTIMIZERS`, the one mapping of the names
  relax() and configs accept (these and ASE's) to classes, imported only when used;
* :mod:`aseleaf.optimize.base` — :class:`OneCallOptimizer`, the step loop they share;
* :mod:`aseleaf.optimize.lbfgsb` — :class:`LBFGSB`, SciPy's L-BFGS-B by reverse
  communication;
* :mod:`aseleaf.optimize.lbfgs` — :class:`LeafLBFGS`, compact L-BFGS in Numba,
  relax()'s default;
* :mod:`aseleaf.optimize.newton` — :class:`~aseleaf.optimize.newton.LeafNewton`,
  LeafLBFGS far from a minimum and Newton on the exact Hessian near it.

The classes are re-exported here (``from aseleaf.optimize import LeafLBFGS``) and
load on first use, so the registry imports without Numba or ASE.
"""

import importlib as _importlib

#: public name -> the submodule that defines it
_NAMES = {"OneCallOptimizer": "base", "LBFGSB": "lbfgsb", "LeafLBFGS": "lbfgs",
          "compact_weights": "lbfgs", "OPTIMIZERS": "registry", "OptimizerEntry": "registry",
          "make_optimizer": "registry"}

__all__ = list(_NAMES)


def __getattr__(name: str):
    if name not in _NAMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_importlib.import_module(f"{__name__}.{_NAMES[name]}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
