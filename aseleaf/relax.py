"""Relax a sheet with ASE optimizers, at fixed period or with the period λ free.

:func:`relax` checks its arguments, starts (a shape of :mod:`aseleaf.starts`)
or resumes (a checkpoint), hands the loop to a :class:`aseleaf.run.Run`, which
owns the trajectory, checkpoints, guard, signals and progress, and returns a
:class:`RelaxResult`. ASE optimizers make many small NumPy/BLAS calls per
step; on a small machine multi-threaded BLAS makes them much slower, so BLAS
is held to one thread (threadpoolctl). The Numba kernels run on
``ASELEAF_THREADS`` threads (:data:`aseleaf.calculator.THREADS`, default 1:
serial wins on a loaded 2-core machine), and LeafNewton's factorisations on
every core (:data:`aseleaf.cholesky.THREADS`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from ase import Atoms

from . import checkpoint as _checkpoint
from . import starts
from .calculator import LeafCalculator
from .calculator import fmax as _fmax
from .errors import InputError, RelaxDiverged
from .io import load
from .optimize import registry as optimizers
from .optimize.registry import BFGS_MAX_ATOMS
from .run import MAX_STRETCH, Run
from .settings import SETTING, RelaxSettings, resolve
from .settings import names as setting_names

__all__ = ["OPTIMIZER_NAMES", "INITIALS", "RelaxResult", "RelaxDiverged", "RelaxSettings",
           "relax", "initial_positions", "BFGS_MAX_ATOMS", "MAX_STRETCH"]

#: optimizer names (the keys of :data:`aseleaf.optimize.registry.OPTIMIZERS`)
OPTIMIZER_NAMES = tuple(optimizers.OPTIMIZERS)
INITIALS = starts.INITIALS


def __getattr__(name: str):
    if name == "OPTIMIZERS":  # a tuple of names here, a dict in aseleaf.optimize.registry
        import warnings

        warnings.warn("aseleaf.relax.OPTIMIZERS is deprecated: use OPTIMIZER_NAMES (names) or "
                      "aseleaf.optimize.registry.OPTIMIZERS (the registry)", DeprecationWarning,
                      stacklevel=2)
        return OPTIMIZER_NAMES
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass
class RelaxResult:
    """What a relaxation reached.

    Parameters
    ----------
    energy : float
        The final energy, in 𝒦a³.
    fmax : float
        The largest atomic force at the end, in 𝒦a².
    steps : int
        Optimizer steps taken.
    converged : bool
        Whether ``fmax`` fell to the requested tolerance.
    wall_s : float
        This call's wall time in s, from the optimizer's set-up to the end of its loop
        (the start shape or checkpoint read before it is not counted, nor the first
        run's compilation of the kernels: :func:`aseleaf.warmup.compile_kernels`).
        With ``escape``, it includes the stability checks and the runs after each
        escape.
    period : float or None
        The strip's period at the end, in a (None: not x-periodic).
    n_atoms, n_bonds : int
        The sheet's atoms and bonds.
    optimizer : str
        The optimizer's name.
    initial : str
        The label of the starting shape (:func:`initial_positions`).
    interrupted : bool, optional
        Whether SIGINT or SIGTERM stopped the run early.
    atoms : ase.Atoms or None, optional
        The relaxed sheet.
    history : list of list of float, optional
        Rows (step, energy, fmax) every :data:`aseleaf.run.HISTORY_EVERY` steps and at
        the last.
    wall_s_total : float, optional
        ``wall_s`` plus the ``wall_s`` of every earlier part of the run that this one
        resumed, so it equals ``wall_s`` on a fresh run and is never smaller (with
        ``escape``, it too includes the stability checks and later runs).
    lambda_min : float or None, optional
        With ``escape``: the lowest non-rigid eigenvalue of the Hessian at the end (𝒦/a).
    escapes : int, optional
        With ``escape``: how many saddles were stepped off on the way.
    """

    energy: float
    fmax: float
    steps: int
    converged: bool
    wall_s: float
    period: float | None
    n_atoms: int
    n_bonds: int
    optimizer: str
    initial: str
    interrupted: bool = False
    atoms: Atoms | None = field(default=None, repr=False)
    history: list[list[float]] = field(default_factory=list, repr=False)
    wall_s_total: float = 0.0
    #: with ``escape``: the lowest non-rigid eigenvalue of the Hessian at the end (𝒦/a), and
    #: how many saddles were stepped off on the way
    lambda_min: float | None = None
    escapes: int = 0

    def todict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("atoms")
        d.pop("history")
        return d


def initial_positions(atoms: Atoms, initial: str | Atoms | Path, seed: int | None = 0,
                      noise: float = 1e-3, options: dict[str, Any] | None = None
                      ) -> tuple[np.ndarray, np.ndarray, str]:
    """(positions, cell, label) of a starting shape for ``atoms``'s sheet.

    ``initial`` is ``"current"`` (as given), a start of :mod:`aseleaf.starts`
    (``"flat"``, ``"analytic"``, ``"taper"``, ``"waves"``: ``seed``, ``noise``
    and ``options`` are its options), an Atoms, or a trajectory path (its
    last frame).

    Parameters
    ----------
    atoms : ase.Atoms
        The sheet the shape is for.
    initial : str or ase.Atoms or pathlib.Path
        The starting shape, as above.
    seed : int or None, optional
        Random seed of a start's noise.
    noise : float, optional
        Amplitude of a start's random displacements, in a.
    options : dict or None, optional
        Further options of the start.

    Returns
    -------
    positions : numpy.ndarray
        Shape (N, 3): atom positions, in a.
    cell : numpy.ndarray
        Shape (3, 3): the cell (that of ``atoms``, or of a given Atoms or trajectory).
    label : str
        ``"current"``, the start's name, or ``"given"`` for an Atoms or trajectory.

    Raises
    ------
    InputError
        If ``initial`` is none of these, or a given shape has a different atom count.
    """
    cell = atoms.cell.array.copy()
    if isinstance(initial, str) and initial == "current":
        return atoms.positions.copy(), cell, "current"
    if isinstance(initial, str) and initial in starts.STARTS:
        return (starts.positions(atoms, initial, seed=seed, noise=noise, **(options or {})),
                cell, initial)
    named_path = isinstance(initial, Path) or (isinstance(initial, str) and (
        initial.endswith(".traj") or Path(initial).exists()))
    if not (isinstance(initial, Atoms) or named_path):
        raise InputError(f"initial must be one of {', '.join(INITIALS)}, an Atoms or a .traj "
                         f"path; got {initial!r}")
    given = initial if isinstance(initial, Atoms) else load(initial)
    if len(given) != len(atoms):
        raise InputError(f"the initial shape has {len(given)} atoms; the sheet has "
                         f"{len(atoms)}")
    return given.positions.copy(), given.cell.array.copy(), "given"


def _check_arguments(atoms, fmax, steps, optimizer, free_period, checkpoint, resume) -> None:
    if not isinstance(getattr(atoms, "calc", None), LeafCalculator):
        raise InputError("relax() needs Atoms from aseleaf.strip/cylinder/load, with a "
                         "LeafCalculator attached")
    if not (isinstance(fmax, int | float) and math.isfinite(fmax) and fmax > 0):
        raise InputError(f"fmax must be a positive number, got {fmax!r}")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise InputError(f"steps must be a non-negative integer, got {steps!r}")
    if free_period and not atoms.pbc[0]:
        raise InputError("free_period needs an x-periodic strip (give the strip a period)")
    if resume and checkpoint is None:
        raise InputError("resume=True needs the checkpoint path to resume from")
    bad = optimizers.check(optimizer, len(atoms))
    if bad:
        raise InputError(bad[0])


def _resume(atoms: Atoms, checkpoint, run_meta: dict[str, Any]) -> dict[str, Any]:
    """Load ``checkpoint`` into ``atoms``, refusing when anything but the step budget changed."""
    saved = _checkpoint.load(checkpoint)
    changes = [f"{key}: {a!r} -> {b!r}" for key, a, b in diff(saved["meta"], run_meta)]
    if changes:
        raise InputError(f"cannot resume from {str(checkpoint)!r}: the run changed "
                         f"({'; '.join(changes)}); start a new run instead")
    atoms.cell = saved["cell"]
    atoms.positions = saved["positions"]
    return saved


def _target(atoms: Atoms, free_period: bool, saved: dict[str, Any] | None):
    """What the optimizer moves: the atoms, or the atoms and λ through a cell filter."""
    if not free_period:
        return atoms
    from ase.filters import FrechetCellFilter

    target = FrechetCellFilter(atoms, mask=[1, 0, 0, 0, 0, 0])
    if saved is not None and saved["orig_cell"] is not None:
        target.orig_cell = saved["orig_cell"]
    return target


def relax(
    atoms: Atoms,
    fmax: float = SETTING,
    steps: int = SETTING,
    optimizer: str = SETTING,
    trajectory: str | Path | None = None,
    logfile: str | Path | None = None,
    free_period: bool = SETTING,
    initial: str | Atoms | Path = SETTING,
    seed: int | None = SETTING,
    noise: float = SETTING,
    start_options: dict[str, Any] | None = SETTING,
    maxstep: float | None = SETTING,
    traj_interval: int = SETTING,
    progress: bool | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_interval: int = SETTING,
    checkpoint_seconds: float | None = SETTING,
    resume: bool = False,
    meta: dict[str, Any] | None = None,
    handle_signals: bool = True,
    escape: bool = SETTING,
    settings: RelaxSettings | None = None,
) -> RelaxResult:
    """Relax ``atoms`` (its LeafCalculator attached) until every force is below ``fmax``.

    Minimises Eq. `energy2` over the positions (and, with ``free_period``, λ):

    .. math:: E = \\frac{\\mathcal{K}}{2a}\\sum_b (|u_b|^2 - \\Delta_b\\cdot g\\cdot\\Delta_b)^2,
              \\qquad \\max_i |F_i| < f_\\mathrm{max}.

    Parameters
    ----------
    atoms : ase.Atoms
        A sheet from :func:`aseleaf.strip`, :func:`aseleaf.cylinder` or
        :func:`aseleaf.load`; left at the final shape.
    settings : RelaxSettings, optional
        Every setting at once (:class:`aseleaf.settings.RelaxSettings`); a keyword
        given as well overrides it. Its defaults are relax()'s: LeafLBFGS to fmax
        1e-4 in at most 100,000 steps from the current shape, a frame every 100
        steps, a checkpoint every 500 steps or 300 s.
    fmax, steps : float, int
        Stop when max |F_i| < ``fmax`` (𝒦a²) or after ``steps`` steps in all.
    optimizer : str
        A name of :data:`aseleaf.optimize.registry.OPTIMIZERS` (FIRE, FIRE2, LBFGS,
        PreconLBFGS, BFGS of ASE; LeafLBFGS, LBFGSB, LeafNewton of
        :mod:`aseleaf.optimize`); ``maxstep`` is passed to it when given. The
        default, LeafLBFGS, reached fmax 1e-4 in the least time on the strip,
        Fig. 1 and trumpet cases measured (benchmarks/README.md; SciPy's L-BFGS-B
        takes fewer steps on some, each dearer); LeafNewton reaches tight
        tolerances (1e-8) in far fewer steps (docs/second_order.md).
    trajectory, traj_interval
        An ASE trajectory, a frame every ``traj_interval`` steps and the last
        (``info["step"]`` is its step), with the calculator's parameters, so
        :func:`aseleaf.load` rebuilds the sheet. ``logfile``: ASE's text log.
    free_period : bool
        Relax λ = cell[0, 0] too, through ``FrechetCellFilter(atoms, mask=[1, 0, 0, 0, 0, 0])``.
    initial : str, Atoms or path
        ``"current"`` (as given) or a start of :mod:`aseleaf.starts` with
        ``seed``, ``noise`` (units of a) and ``start_options``; or an Atoms or
        trajectory to take positions and cell from.
    progress : bool or None
        A tqdm bar (default: when stderr is a terminal; otherwise a line on
        stderr every 30 s).
    checkpoint, checkpoint_interval, checkpoint_seconds, resume, meta
        Save the state (positions, cell, optimizer state, step, history)
        atomically every ``checkpoint_interval`` steps or
        ``checkpoint_seconds``, and at the end. ``resume=True`` continues
        from it step for step (the trajectory is cut back to its step),
        refusing if the sheet, optimizer or ``meta`` changed; a finished run
        resumes to its end at once.
    handle_signals : bool
        SIGINT/SIGTERM stop the run at the next step (``result.interrupted``).
    escape : bool
        Once converged, check the state with :func:`aseleaf.stability.stability`; at a
        saddle, step off along the negative mode (the side of lower energy, atoms
        moved at most 0.1 a) and relax again, up to :data:`MAX_ESCAPES` times
        (those runs are not checkpointed). ``lambda_min`` of the result is the
        lowest non-rigid eigenvalue of the state it ends in.

    Returns
    -------
    RelaxResult

    Raises
    ------
    InputError
        For bad arguments, before any work.
    RelaxDiverged
        On NaN/Inf forces, a bond stretched beyond :data:`MAX_STRETCH` or a
        runaway energy, with ``atoms`` put back at the last good state.
    """
    from threadpoolctl import threadpool_limits

    from .warmup import compile_kernels

    s = resolve(settings, **{k: v for k, v in locals().items() if k in setting_names()})
    fmax, steps, optimizer, free_period, maxstep = (s.fmax, s.steps, s.optimizer,
                                                    s.free_period, s.maxstep)
    _check_arguments(atoms, fmax, steps, optimizer, free_period, checkpoint, resume)
    run_meta = {"optimizer": optimizer, "free_period": bool(free_period),
                "calc": atoms.calc.todict(), "user": meta or {}}
    compile_kernels(atoms, optimizer, free_period, relax, announce=progress is not False)
    saved, label = None, "resumed"
    if resume:
        saved = _resume(atoms, checkpoint, run_meta)
    else:
        atoms.positions, atoms.cell, label = initial_positions(atoms, s.initial, s.seed, s.noise,
                                                               s.start_options)
    target = _target(atoms, free_period, saved)
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"), optimizers.make_optimizer(
            optimizer, target, len(atoms), free_period,
            logfile=None if logfile is None else str(logfile), maxstep=maxstep) as opt, Run(
            atoms, target, opt, steps=steps, trajectory=trajectory,
            traj_interval=s.traj_interval, checkpoint=checkpoint,
            checkpoint_interval=s.checkpoint_interval,
            checkpoint_seconds=s.checkpoint_seconds, meta=run_meta, progress=progress,
            handle_signals=handle_signals, maxstep=maxstep, saved=saved, started=t0) as run:
        run.loop(fmax)
    result = _result(atoms, opt, run, time.perf_counter() - t0, optimizer, label)
    return (_escape(result, fmax, steps, optimizer, progress, handle_signals) if s.escape
            else result)


def _result(atoms: Atoms, opt, run: Run, wall_s: float, optimizer: str, label: str
            ) -> RelaxResult:
    """The RelaxResult of a finished loop."""
    return RelaxResult(
        energy=float(atoms.get_potential_energy()), fmax=_fmax(atoms.get_forces()),
        steps=int(opt.nsteps), converged=run.converged, wall_s=wall_s,
        period=float(atoms.cell[0, 0]) if atoms.pbc[0] else None, n_atoms=len(atoms),
        n_bonds=atoms.calc.lattice.n_bonds, optimizer=optimizer, initial=label,
        interrupted=run.stop.requested, atoms=atoms, history=run.history,
        wall_s_total=run.wall_before + wall_s)


#: the most saddles ``relax(..., escape=True)`` steps off before it gives up
MAX_ESCAPES = 5


def _escape(result: RelaxResult, fmax: float, steps: int, optimizer: str, progress,
            handle_signals: bool) -> RelaxResult:
    """Step off saddles along the negative mode and relax again (``relax(escape=True)``)."""
    from .stability import stability

    atoms, start, wall_s, wall_s_total = (result.atoms, time.perf_counter(), result.wall_s,
                                          result.wall_s_total)
    for n in range(MAX_ESCAPES + 1):
        if not result.converged or result.interrupted:
            break
        st = stability(atoms, k=1)
        result.lambda_min, result.escapes = st.lowest, n
        if st.minimum or n == MAX_ESCAPES:
            break
        mode = st.modes[0]
        step = 0.1 * atoms.calc.parameters["sheet"].get("a", 1.0) / np.abs(mode).max()
        x0, trials = atoms.positions.copy(), []
        for sign in (1.0, -1.0):
            atoms.positions = x0 + sign * step * mode
            trials.append((atoms.get_potential_energy(), sign))
        atoms.positions = x0 + min(trials)[1] * step * mode
        done = result.steps
        result = relax(atoms, fmax=fmax, steps=max(0, steps - done), optimizer=optimizer,
                       progress=progress, handle_signals=handle_signals)
        result.steps += done
        result.escapes = n + 1
    extra = time.perf_counter() - start  # the stability checks and the escape runs
    result.wall_s, result.wall_s_total = wall_s + extra, wall_s_total + extra
    return result


def diff(a: Any, b: Any, prefix: str = ""):
    """(dotted key, a, b) for every leaf where two nested dicts differ (as JSON)."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            yield from diff(a.get(key), b.get(key), f"{prefix}{key}." if prefix or key else key)
    elif _norm(a) != _norm(b):
        yield prefix.rstrip("."), a, b


def _norm(x: Any) -> Any:
    import json

    return json.loads(json.dumps(x, default=str))
