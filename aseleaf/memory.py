"""How much memory a relaxation needs, estimated before its sheet is allocated.

The estimate is the process's fixed cost (Python, NumPy, SciPy, ASE, Numba and
the compiled kernels) plus bytes per atom of the sheet (positions, forces,
bonds, rest lengths) and of the optimizer's state (its history), all measured
as peak resident memory (``ru_maxrss``) of a fresh process at 100,000 and
400,000 atoms and taken from the difference (strips 500 × 100 and 500 × 400,
two layers, 12 steps; ASE's LBFGS to its full memory of 100 steps at 40,000
and 160,000 atoms):

=================  ===============  =====================================
what               bytes per atom   note
=================  ===============  =====================================
sheet, g of y      153              one rest length per row
sheet, g of x, y   296              a rest length per bond
FIRE               184
LeafLBFGS          449              float32 history, allocated at once
LBFGSB             1,260            SciPy's work array
LBFGS (ASE)        9,940            at its memory of 100 steps
LeafNewton         11,200           sparse Hessian and its Cholesky factor
=================  ===============  =====================================

FIRE2 counts as FIRE, PreconLBFGS as LBFGS, and BFGS as its dense
3N × 3N Hessian. The self-contact term's Verlet list is not counted: it
grows with how much of the sheet folds close to itself.
"""

from __future__ import annotations

from .errors import InputError

__all__ = ["FIXED_BYTES", "SHEET_BYTES", "OPTIMIZER_BYTES", "estimate", "available", "check"]

#: the process before any sheet: interpreter, libraries, compiled kernels (measured ~170 MB)
FIXED_BYTES = 200 * 2**20
#: bytes per atom of a sheet: (metric of y alone, metric that may depend on x)
SHEET_BYTES = (153, 296)
#: bytes per atom of an optimizer's state (BFGS: its dense Hessian, added apart)
OPTIMIZER_BYTES = {"FIRE": 184, "FIRE2": 184, "LeafLBFGS": 449, "LBFGSB": 1260,
                   "LBFGS": 9940, "PreconLBFGS": 9940, "BFGS": 184, "LeafNewton": 11_200}


def estimate(n_atoms: int, optimizers: list[str], x_metric: bool) -> dict[str, int]:
    """Bytes a relaxation of ``n_atoms`` needs.

    Parameters
    ----------
    n_atoms : int
        Atoms of the sheet.
    optimizers : list of str
        The optimizers of the run's stages (one lives at a time).
    x_metric : bool
        Whether the metric may depend on x (a rest length per bond).

    Returns
    -------
    dict
        ``sheet``, ``optimizer`` (the largest of ``optimizers``) and ``total``
        with :data:`FIXED_BYTES`, in bytes.

    Examples
    --------
    >>> estimate(72_000, ["FIRE", "LeafNewton"], x_metric=False)["optimizer"]
    806400000
    """
    opt = max(n_atoms * OPTIMIZER_BYTES.get(name, OPTIMIZER_BYTES["LBFGS"])
              + (2 * (3 * n_atoms) ** 2 * 8 if name == "BFGS" else 0) for name in optimizers)
    sheet = n_atoms * SHEET_BYTES[bool(x_metric)]
    return {"sheet": sheet, "optimizer": opt, "total": FIXED_BYTES + sheet + opt}


def available() -> int | None:
    """Memory available to a new allocation.

    Returns
    -------
    int or None
        Bytes: MemAvailable of /proc/meminfo, else psutil's, else None (unknown).
    """
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        import psutil
    except ImportError:
        return None
    return int(psutil.virtual_memory().available)


def _gib(n: int) -> str:
    return f"{n / 2**30:.1f} GiB"


def check(config, force: bool = False) -> dict[str, int]:
    """The estimate of :func:`estimate` for a run, checked against the memory available.

    Parameters
    ----------
    config : aseleaf.config.RunConfig
        The run: its sheet, metric and the optimizers of its stages.
    force : bool
        Return the estimate even when it exceeds the memory available.

    Returns
    -------
    dict
        As :func:`estimate`.

    Raises
    ------
    InputError
        When the total exceeds the memory available (and not ``force``), with
        a smaller sheet or a leaner optimizer suggested.
    """
    from .lattice import depends_on_x
    from .metric import from_dict

    s = config.sheet
    n = s["nx"] * s["ny"] * s["layers"]
    names = list(dict.fromkeys(st["optimizer"] for st in [config.relax, *config.stages]))
    est = estimate(n, names, depends_on_x(from_dict(config.metric)))
    free = available()
    if not force and free is not None and est["total"] > free:
        most = max(OPTIMIZER_BYTES.get(name, OPTIMIZER_BYTES["LBFGS"]) for name in names)
        leaner = [k for k in ("FIRE", "LeafLBFGS") if OPTIMIZER_BYTES[k] < most]
        raise InputError(
            f"the sheet {s['nx']} × {s['ny']} × {s['layers']} = {n:,} atoms needs about "
            f"{_gib(est['total'])} (sheet {_gib(est['sheet'])}, {' / '.join(names)} "
            f"{_gib(est['optimizer'])}, libraries {_gib(FIXED_BYTES)}); "
            f"{_gib(free)} is available: choose a smaller sheet"
            + (f" or a leaner optimizer ({', '.join(leaner)})" if leaner else "")
            + ", or pass --force to try anyway")
    return est
