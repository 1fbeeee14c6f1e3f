"""Checkpoints of a relaxation: positions, cell, optimizer state, step, settings.

A checkpoint is one ``.npz`` file (no pickles: ``allow_pickle=False``) written
through a temporary file and a rename, so a process killed at any moment —
SIGKILL included — leaves the previous checkpoint intact. The optimizer's
state is captured from its plain attributes (numbers, arrays and lists of
arrays, e.g. FIRE's velocity and time step, LBFGS's s/y/ρ history), so a
resumed FIRE or LBFGS run follows the uninterrupted one step for step.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .io import AtomicPath, jsonable

__all__ = ["save", "load", "optimizer_state", "restore_optimizer_state"]

FORMAT = "aseleaf-checkpoint-1"
# attributes that belong to the run's plumbing, not the optimizer's state
_SKIP = {"optimizable", "atoms", "observers", "logfile", "trajectory", "_orig_trajectory",
         "comm", "restart", "nsteps", "max_steps", "fmax", "precon", "_precon_cache",
         "_solver", "_projected_solver", "_hessian_pattern", "_hessian_data",
         "_hessian_blocks"}


def _capture(obj: Any, prefix: str, arrays: dict, scalars: dict, lists: dict) -> None:
    for name, v in vars(obj).items():
        key = prefix + name
        if name in _SKIP or callable(v):
            continue
        if isinstance(v, bool | int | float | str | type(None)) or isinstance(v, np.generic):
            scalars[key] = v.item() if isinstance(v, np.generic) else v
        elif isinstance(v, np.ndarray) and v.dtype != object:
            arrays[key] = v
        elif isinstance(v, list) and all(isinstance(e, np.ndarray | float | int | np.generic)
                                         for e in v):
            lists[key] = len(v)
            if v:
                arrays[key] = np.stack([np.asarray(e, dtype=float) for e in v])
        elif hasattr(v, "__dict__") and not prefix:  # one level down: e.g. LBFGS's .state
            _capture(v, f"{name}.", arrays, scalars, lists)


def optimizer_state(opt) -> dict[str, Any]:
    """The optimizer's plain state, to save with :func:`save`.

    Parameters
    ----------
    opt : ase.optimize.optimize.Optimizer
        Any ASE or aseleaf optimizer.

    Returns
    -------
    dict
        ``{"arrays": ..., "scalars": ..., "lists": ...}``: its NumPy arrays,
        JSON scalars and list lengths by attribute name.
    """
    arrays: dict[str, np.ndarray] = {}
    scalars: dict[str, Any] = {}
    lists: dict[str, int] = {}
    _capture(opt, "", arrays, scalars, lists)
    return {"arrays": arrays, "scalars": scalars, "lists": lists}


def restore_optimizer_state(opt, state: dict[str, Any]) -> None:
    """Put a captured state back into a freshly made optimizer of the same class.

    Parameters
    ----------
    opt : ase.optimize.optimize.Optimizer
        The new optimizer, modified in place.
    state : dict
        What :func:`optimizer_state` returned (``load(path)["optimizer"]``).
    """
    def target(key: str):
        head, _, tail = key.rpartition(".")
        return (getattr(opt, head) if head else opt), tail

    for key, value in state["scalars"].items():
        obj, name = target(key)
        setattr(obj, name, value)
    for key, value in state["arrays"].items():
        if key in state["lists"]:
            continue
        obj, name = target(key)
        setattr(obj, name, np.array(value))
    for key, n in state["lists"].items():
        obj, name = target(key)
        stacked = state["arrays"].get(key)
        items = [] if n == 0 else [np.array(row) for row in stacked]
        if items and stacked.ndim == 1:
            items = [float(x) for x in stacked]
        setattr(obj, name, items)


def save(path: str | Path, *, step: int, positions, cell, opt, meta: dict[str, Any],
         orig_cell=None, target_steps: int | None = None, history=(),
         finished: bool = False, wall_s: float = 0.0) -> None:
    """Write a checkpoint atomically. ``meta`` must match on resume; ``target_steps`` need not.

    ``history`` holds rows (step, energy, fmax) of the run so far; ``finished``
    says the run ended (converged or out of steps) rather than paused.

    Parameters
    ----------
    path : str or Path
        The ``.npz`` to write (through a temporary file and a rename).
    step : int
        Optimizer steps done.
    positions, cell : numpy.ndarray
        The state; ``orig_cell`` the cell filter's reference cell, if any.
    opt : ase.optimize.optimize.Optimizer
        Whose state (:func:`optimizer_state`) is saved.
    meta : dict
        What the run is (sheet, metric, optimizer); checked on resume.
    target_steps : int, optional
        The step budget.
    history : sequence
        Rows (step, energy, fmax).
    finished : bool
        The run ended rather than paused.
    wall_s : float
        Wall time spent so far.
    """
    state = optimizer_state(opt)
    header = {"format": FORMAT, "step": int(step), "meta": meta, "target_steps": target_steps,
              "finished": bool(finished), "wall_s": float(wall_s),
              "scalars": state["scalars"], "lists": state["lists"],
              "optimizer_arrays": sorted(state["arrays"])}
    payload = {"header": np.array(json.dumps(header, default=jsonable)),
               "positions": np.asarray(positions), "cell": np.asarray(cell),
               "history": np.asarray(history, dtype=float).reshape(-1, 3)}
    if orig_cell is not None:
        payload["orig_cell"] = np.asarray(orig_cell)
    for key, arr in state["arrays"].items():
        payload[f"opt:{key}"] = arr
    with AtomicPath(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **payload)


def load(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save`.

    Parameters
    ----------
    path : str or Path
        The ``.npz``.

    Returns
    -------
    dict
        ``step``, ``meta``, ``target_steps``, ``finished``, ``wall_s``,
        ``history``, ``positions``, ``cell``, ``orig_cell`` and ``optimizer``
        (for :func:`restore_optimizer_state`).

    Raises
    ------
    InputError
        When the file is missing or not a readable aseleaf checkpoint.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no checkpoint at {str(path)!r}")
    try:
        with np.load(path, allow_pickle=False) as z:
            header = json.loads(str(z["header"]))
            if header.get("format") != FORMAT:
                raise InputError(f"{str(path)!r} is not an aseleaf checkpoint")
            arrays = {k[4:]: z[k] for k in z.files if k.startswith("opt:")}
            out = {"step": header["step"], "meta": header["meta"],
                   "target_steps": header.get("target_steps"),
                   "finished": header.get("finished", False),
                   "wall_s": header.get("wall_s", 0.0),
                   "history": z["history"].tolist() if "history" in z.files else [],
                   "positions": z["positions"],
                   "cell": z["cell"], "orig_cell": z["orig_cell"] if "orig_cell" in z.files
                   else None,
                   "optimizer": {"arrays": arrays, "scalars": header["scalars"],
                                 "lists": header["lists"]}}
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"{str(path)!r} is not a readable aseleaf checkpoint "
                         f"({type(exc).__name__}: {exc})") from None
    return out

