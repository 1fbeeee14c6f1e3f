"""Relax a sheet with ASE optimizers, at fixed period or with the period λ free.

ASE optimizers make many small NumPy/BLAS calls per step; on a small machine
multi-threaded BLAS makes them much slower, so :func:`relax` holds BLAS to one
thread (threadpoolctl) while the Numba kernels use every core.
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
from .errors import InputError

__all__ = ["OPTIMIZERS", "RelaxResult", "RelaxDiverged", "relax", "initial_positions",
           "BFGS_MAX_ATOMS", "MAX_STRETCH"]

OPTIMIZERS = ("FIRE", "FIRE2", "LBFGS", "PreconLBFGS", "BFGS")
#: BFGS keeps a dense 3N×3N Hessian; above this many atoms it is refused.
BFGS_MAX_ATOMS = 3000
INITIALS = ("current", "flat", "analytic", "taper")


@dataclass
class RelaxResult:
    """What a relaxation reached. ``energy`` in 𝒦a³; ``fmax`` the largest atomic force."""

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

    def todict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("atoms")
        return d


def _optimizer_class(name: str, n_atoms: int):
    from ase.optimize import BFGS, FIRE, LBFGS
    from ase.optimize.fire2 import FIRE2
    from ase.optimize.precon import PreconLBFGS

    classes = {"FIRE": FIRE, "FIRE2": FIRE2, "LBFGS": LBFGS, "PreconLBFGS": PreconLBFGS,
               "BFGS": BFGS}
    if name not in classes:
        raise InputError(f"unknown optimizer {name!r}; valid optimizers are "
                         f"{', '.join(OPTIMIZERS)}")
    if name == "BFGS" and n_atoms > BFGS_MAX_ATOMS:
        gib = (3 * n_atoms) ** 2 * 8 / 2**30
        raise InputError(f"BFGS stores a dense {3 * n_atoms}×{3 * n_atoms} Hessian ({gib:.1f} GiB) "
                         f"for {n_atoms} atoms; it is refused above {BFGS_MAX_ATOMS} atoms. "
                         "Use LBFGS, PreconLBFGS or FIRE")
    return classes[name]


def initial_positions(atoms: Atoms, initial: str | Atoms | Path, seed: int | None = 0,
                      noise: float = 1e-3) -> tuple[np.ndarray, np.ndarray, str]:
    """(positions, cell, label) of a starting shape for ``atoms``'s sheet.

    ``initial`` is ``"current"`` (as given), ``"flat"`` (flat, compressed into
    the period, seeded z-noise of amplitude ``noise``·a), ``"analytic"`` (the
    oscillating solution Eq. `vectors` of Sec. VIII for a linear metric),
    ``"taper"`` (a cylinder on the surface of revolution nearest its metric,
    :func:`aseleaf.lattice.taper_positions`), an Atoms, or a trajectory path
    (its last frame).
    """
    from .lattice import SheetSpec, flat_positions, taper_positions

    if isinstance(initial, str) and initial in INITIALS:
        cell = atoms.cell.array.copy()
        if initial == "current":
            return atoms.positions.copy(), cell, "current"
        if initial == "analytic":
            from .analytic import sheet_start

            return sheet_start(atoms), cell, "analytic"
        if initial == "taper":
            return taper_positions(atoms.calc.lattice, noise=noise, seed=seed), cell, "taper"
        spec = _with_period(SheetSpec(**atoms.calc.parameters["sheet"]), atoms)
        return (flat_positions(spec, atoms.calc.lattice.material_i3, noise=noise, seed=seed),
                cell, "flat")
    named_path = isinstance(initial, Path) or (isinstance(initial, str) and (
        initial.endswith(".traj") or Path(initial).exists()))
    if not (isinstance(initial, Atoms) or named_path):
        raise InputError(f"initial must be one of {', '.join(INITIALS)}, an Atoms or a .traj "
                         f"path; got {initial!r}")
    if not isinstance(initial, Atoms):
        from .io import load

        initial = load(initial)
    if len(initial) != len(atoms):
        raise InputError(f"the initial shape has {len(initial)} atoms; the sheet has "
                         f"{len(atoms)}")
    return initial.positions.copy(), initial.cell.array.copy(), "given"


def _with_period(spec, atoms: Atoms):
    from dataclasses import replace

    if spec.geometry == "strip" and atoms.pbc[0]:
        return replace(spec, period=float(atoms.cell[0, 0]))
    return spec


def relax(
    atoms: Atoms,
    fmax: float = 1e-4,
    steps: int = 100_000,
    optimizer: str = "FIRE",
    trajectory: str | Path | None = None,
    logfile: str | Path | None = None,
    free_period: bool = False,
    initial: str | Atoms | Path = "current",
    seed: int | None = 0,
    noise: float = 1e-3,
    maxstep: float | None = None,
    traj_interval: int = 100,
    progress: bool | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_interval: int = 500,
    checkpoint_seconds: float | None = 300.0,
    resume: bool = False,
    meta: dict[str, Any] | None = None,
    handle_signals: bool = True,
) -> RelaxResult:
    """Relax ``atoms`` (its LeafCalculator attached) until every force is below ``fmax``.

    ``free_period`` lets λ = cell[0,0] relax too, through
    ``FrechetCellFilter(atoms, mask=[1, 0, 0, 0, 0, 0])``. The trajectory (every
    ``traj_interval`` steps and the last; each frame's ``info["step"]`` is its
    step) holds the real Atoms with calculator parameters, so
    :func:`aseleaf.load` rebuilds it. ``progress`` shows a tqdm bar (default:
    when stderr is a terminal).

    Long runs: with ``checkpoint`` the state (positions, cell, optimizer state,
    step) is saved atomically every ``checkpoint_interval`` steps or
    ``checkpoint_seconds``, whichever comes first, and at the end.
    ``resume=True`` continues from that checkpoint (the trajectory is cut back
    to the checkpoint's step, then appended to), refusing if the sheet,
    optimizer or ``meta`` changed. SIGINT/SIGTERM stop the run cleanly at the
    next step (``result.interrupted``); NaN/Inf forces, bonds stretched
    beyond :data:`MAX_STRETCH` or a runaway energy raise :class:`RelaxDiverged`
    with ``atoms`` put back at the last good state. ``atoms`` is left at the
    final shape.
    """
    from threadpoolctl import threadpool_limits

    from .calculator import LeafCalculator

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
    opt_class = _optimizer_class(optimizer, len(atoms))
    run_meta = {"optimizer": optimizer, "free_period": bool(free_period),
                "calc": atoms.calc.todict(), "user": meta or {}}

    saved = None
    if resume:
        saved = _checkpoint.load(checkpoint)
        _refuse_changed(saved["meta"], run_meta, checkpoint)
        atoms.cell = saved["cell"]
        atoms.positions = saved["positions"]
        label = "resumed"
    else:
        pos, cell, label = initial_positions(atoms, initial, seed=seed, noise=noise)
        atoms.cell = cell
        atoms.positions = pos

    target = atoms
    if free_period:
        from ase.filters import FrechetCellFilter

        target = FrechetCellFilter(atoms, mask=[1, 0, 0, 0, 0, 0])
        if saved is not None and saved["orig_cell"] is not None:
            target.orig_cell = saved["orig_cell"]
    kwargs: dict[str, Any] = {"logfile": str(logfile) if logfile is not None else None}
    if maxstep is not None:
        kwargs["maxstep"] = maxstep
    if optimizer == "PreconLBFGS":
        kwargs["variable_cell"] = free_period

    start_step = saved["step"] if saved is not None else 0
    interval = max(1, int(traj_interval))
    guard = _Guard(atoms, maxstep)
    stop = _StopRequest(handle_signals)
    traj = None
    t0 = time.perf_counter()
    converged = False
    with threadpool_limits(limits=1, user_api="blas"), opt_class(target, **kwargs) as opt, stop:
        if saved is not None:
            _checkpoint.restore_optimizer_state(opt, saved["optimizer"])
            opt.nsteps = start_step
        if trajectory is not None:
            traj = _open_trajectory(trajectory, atoms, keep_through=start_step if resume else None)

        def write_frame(step=None):
            atoms.info["step"] = int(opt.nsteps if step is None else step)
            traj.write(atoms)

        def save_checkpoint():
            _checkpoint.save(checkpoint, step=opt.nsteps, positions=atoms.positions,
                             cell=atoms.cell.array, opt=opt, meta=run_meta,
                             orig_cell=getattr(target, "orig_cell", None), target_steps=steps)

        if traj is not None:
            opt.attach(write_frame, interval=interval)
        bar = _progress_bar(steps - start_step, progress)
        last_save = time.perf_counter()
        try:
            for converged in opt.irun(fmax=fmax, steps=max(0, steps - start_step)):
                n = opt.nsteps
                guard.check(n)
                if converged or stop.requested:
                    break
                if bar is not None:
                    _tick(bar, opt, target)
                if checkpoint is not None and n > start_step and (
                        n % max(1, checkpoint_interval) == 0 or (
                            checkpoint_seconds is not None
                            and time.perf_counter() - last_save > checkpoint_seconds)):
                    save_checkpoint()
                    last_save = time.perf_counter()
        except RelaxDiverged:
            guard.restore()
            if traj is not None:
                write_frame(step=guard.good[2])
            raise
        finally:
            if bar is not None:
                bar.close()
            nsteps = int(opt.nsteps)
            if traj is not None:
                if nsteps % interval != 0 and guard.ok:  # the last step was not written
                    write_frame()
                traj.close()
        if checkpoint is not None:
            save_checkpoint()
    wall = time.perf_counter() - t0
    forces = atoms.get_forces()
    lat = atoms.calc.lattice
    return RelaxResult(
        energy=float(atoms.get_potential_energy()),
        fmax=float(np.sqrt((forces**2).sum(axis=1)).max()),
        steps=nsteps,
        converged=bool(converged),
        wall_s=wall,
        period=float(atoms.cell[0, 0]) if atoms.pbc[0] else None,
        n_atoms=len(atoms),
        n_bonds=lat.n_bonds,
        optimizer=optimizer,
        initial=label,
        interrupted=stop.requested,
        atoms=atoms,
    )


def _refuse_changed(saved: dict[str, Any], now: dict[str, Any], path) -> None:
    """Refuse to resume when anything but the step budget changed; say what."""
    changes = [f"{key}: {a!r} -> {b!r}" for key, a, b in _diff(saved, now)]
    if changes:
        raise InputError(f"cannot resume from {str(path)!r}: the run changed "
                         f"({'; '.join(changes)}); start a new run instead")


def _diff(a: Any, b: Any, prefix: str = ""):
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            yield from _diff(a.get(key), b.get(key), f"{prefix}{key}." if prefix or key else key)
    elif _norm(a) != _norm(b):
        yield prefix.rstrip("."), a, b


def _norm(x: Any) -> Any:
    import json

    return json.loads(json.dumps(x, default=str))


def _open_trajectory(path: str | Path, atoms: Atoms, keep_through: int | None):
    """A trajectory to write; on resume, cut back to frames with step ≤ ``keep_through``."""
    from ase.io.trajectory import Trajectory

    path = Path(path)
    if keep_through is None or not path.exists():
        return Trajectory(str(path), "w", atoms)
    kept = []
    try:
        with Trajectory(str(path), "r") as old:
            for k in range(len(old)):
                try:
                    frame = old[k]
                except Exception:  # a frame cut off by a kill
                    break
                if frame.info.get("step", -1) <= keep_through:
                    kept.append(frame)
    except Exception:
        kept = []
    from .io import atomic_path

    with atomic_path(path) as tmp:
        with Trajectory(str(tmp), "w") as new:
            for frame in kept:
                new.write(frame)
    return Trajectory(str(path), "a", atoms)


#: a bond longer than this factor times its rest length stops the run
MAX_STRETCH = 10.0


class RelaxDiverged(RuntimeError):
    """A relaxation that blew up; ``atoms`` has been put back at the last good state."""


class _Guard:
    """Watch for NaN/Inf, flying atoms and runaway energy; remember the last good state."""

    every = 10

    def __init__(self, atoms: Atoms, maxstep):
        self.atoms, self.maxstep, self.ok = atoms, maxstep, True
        self.good = (atoms.positions.copy(), atoms.cell.array.copy(), 0)
        self.e0 = None

    def check(self, step: int) -> None:
        calc = self.atoms.calc
        e = calc.results.get("energy", np.nan)
        f = calc.results.get("forces")
        if self.e0 is None:
            self.e0 = e
        hint = (f"the step size (maxstep = {self.maxstep}) may be too large for this sheet, "
                "or the metric asks for strains the lattice cannot follow")
        if not np.isfinite(e) or f is None or not np.all(np.isfinite(f)):
            self._fail(f"non-finite energy or forces at step {step}; {hint}")
        if e > 100 * abs(self.e0) + len(self.atoms):
            self._fail(f"energy rose from {self.e0:.6g} to {e:.6g} K a^3 by step {step}; {hint}")
        if step % self.every == 0:
            stretch = calc.max_stretch()
            if stretch > MAX_STRETCH:
                self._fail(f"a bond is stretched {stretch:.3g}× its rest length at step {step} "
                           f"(atoms flying apart; limit {MAX_STRETCH}×); {hint}")
            self.good = (self.atoms.positions.copy(), self.atoms.cell.array.copy(), step)

    def _fail(self, message: str) -> None:
        self.ok = False
        raise RelaxDiverged(f"relaxation stopped: {message}. The last good state "
                            f"(step {self.good[2]}) is kept")

    def restore(self) -> None:
        self.atoms.positions, self.atoms.cell = self.good[0], self.good[1]
        self.atoms.info["step"] = self.good[2]


class _StopRequest:
    """While active, SIGINT and SIGTERM ask the loop to stop at the next step.

    A second signal raises KeyboardInterrupt at once. Outside the main thread
    (where Python cannot install handlers) it does nothing.
    """

    def __init__(self, enabled: bool = True):
        self.enabled, self.requested, self.signum, self._old = enabled, False, None, {}

    def __enter__(self):
        import signal
        import threading

        if self.enabled and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested, self.signum = True, signum

    def __exit__(self, *exc):
        import signal

        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old = {}
        return False


def _progress_bar(steps: int, progress: bool | None):
    import sys

    if progress is False or (progress is None and not sys.stderr.isatty()):
        return None
    from tqdm.auto import tqdm

    return tqdm(total=steps, unit="step", desc="relax", leave=False)


def _tick(bar, opt, target) -> None:
    bar.update(1)
    if opt.nsteps % 20 == 0:
        f = target.get_forces()
        bar.set_postfix(E=f"{target.get_potential_energy():.6g}",
                        fmax=f"{np.sqrt((f**2).sum(axis=1)).max():.2e}")
