"""The optimizers :func:`aseleaf.relax` and configs know, by name: one mapping.

Each entry says where the ASE class lives (imported only when used), which
extra keywords it needs and on how many atoms it may run. Adding an
optimizer is one entry in :data:`OPTIMIZERS`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError

__all__ = ["OptimizerEntry", "OPTIMIZERS", "BFGS_MAX_ATOMS", "make_optimizer", "check"]

#: BFGS keeps a dense 3N×3N Hessian; above this many atoms it is refused.
BFGS_MAX_ATOMS = 3000


@dataclass(frozen=True)
class OptimizerEntry:
    """An optimizer class by module path, with the keywords :func:`make_optimizer` adds.

    Parameters
    ----------
    module : str
        The module that defines the class, imported only when it is used.
    cls : str
        The class's name in ``module``.
    max_atoms : int or None, optional
        The most atoms it may relax (None: no limit).
    variable_cell_keyword : str or None, optional
        Keyword that takes ``free_period`` (PreconLBFGS must be told of a variable cell).
    kwargs : dict, optional
        Further keywords passed to the class.
    """

    module: str
    cls: str
    max_atoms: int | None = None
    #: keyword that takes ``free_period`` (PreconLBFGS must be told of a variable cell)
    variable_cell_keyword: str | None = None
    kwargs: dict[str, Any] = field(default_factory=dict)

    def load(self) -> type:
        return getattr(importlib.import_module(self.module), self.cls)


OPTIMIZERS: dict[str, OptimizerEntry] = {
    "FIRE": OptimizerEntry("ase.optimize", "FIRE"),
    "FIRE2": OptimizerEntry("ase.optimize.fire2", "FIRE2"),
    "LBFGS": OptimizerEntry("ase.optimize", "LBFGS"),
    "PreconLBFGS": OptimizerEntry("ase.optimize.precon", "PreconLBFGS",
                                  variable_cell_keyword="variable_cell"),
    "BFGS": OptimizerEntry("ase.optimize", "BFGS", max_atoms=BFGS_MAX_ATOMS),
    # SciPy's L-BFGS-B driven from ASE's step loop (aseleaf.optimize.lbfgsb)
    "LBFGSB": OptimizerEntry("aseleaf.optimize.lbfgsb", "LBFGSB"),
    # L-BFGS in compact form on a preallocated float32 history, in Numba (aseleaf.optimize)
    "LeafLBFGS": OptimizerEntry("aseleaf.optimize.lbfgs", "LeafLBFGS"),
    # LeafLBFGS far from a minimum, Newton on the exact sparse Hessian near it
    "LeafNewton": OptimizerEntry("aseleaf.optimize.newton", "LeafNewton"),
}


def check(name: Any, n_atoms: int | None = None) -> list[str]:
    """Why optimizer ``name`` cannot relax ``n_atoms`` atoms (empty when it can).

    Parameters
    ----------
    name : Any
        The optimizer's name, a key of :data:`OPTIMIZERS` (anything else is a problem).
    n_atoms : int or None, optional
        The number of atoms to relax; None skips the size limit.

    Returns
    -------
    list of str
        At most one problem: an unknown name, or too many atoms for the optimizer.

    Examples
    --------
    >>> from aseleaf.optimize.registry import check
    >>> check("FIRE", 10**6)
    []
    >>> check("BFGS", 4000)[0][:40]
    'BFGS stores a dense 12000×12000 Hessian '
    """
    if not isinstance(name, str) or name not in OPTIMIZERS:
        return [f"unknown optimizer {name!r}; valid optimizers are {', '.join(OPTIMIZERS)}"]
    limit = OPTIMIZERS[name].max_atoms
    if n_atoms is not None and limit is not None and n_atoms > limit:
        gib = (3 * n_atoms) ** 2 * 8 / 2**30
        return [f"{name} stores a dense {3 * n_atoms}×{3 * n_atoms} Hessian ({gib:.1f} GiB) for "
                f"{n_atoms} atoms; it is refused above {limit} atoms. Use LBFGS, PreconLBFGS "
                "or FIRE"]
    return []


def make_optimizer(name: str, target, n_atoms: int, free_period: bool = False,
                   logfile: str | None = None, maxstep: float | None = None):
    """The ASE optimizer ``name`` on ``target`` (Atoms or a cell filter).

    Parameters
    ----------
    name : str
        The optimizer's name, a key of :data:`OPTIMIZERS`.
    target : ase.Atoms or ase.filters.Filter
        What to relax: the sheet, or a cell filter of it (``free_period``).
    n_atoms : int
        The number of atoms, checked against the optimizer's limit.
    free_period : bool, optional
        Whether the cell varies; passed to optimizers with a ``variable_cell_keyword``.
    logfile : str or None, optional
        ASE's log file (``"-"``: standard output; None: no log).
    maxstep : float or None, optional
        The largest step, in a; None keeps the optimizer's default.

    Returns
    -------
    ase.optimize.optimize.Optimizer
        The optimizer, not yet run.

    Raises
    ------
    InputError
        If :func:`check` finds a problem.
    """
    bad = check(name, n_atoms)
    if bad:
        raise InputError(bad[0])
    entry = OPTIMIZERS[name]
    kwargs: dict[str, Any] = {"logfile": logfile, **entry.kwargs}
    if maxstep is not None:
        kwargs["maxstep"] = maxstep
    if entry.variable_cell_keyword:
        kwargs[entry.variable_cell_keyword] = free_period
    return entry.load()(target, **kwargs)
