"""The plumbing of one relaxation loop: trajectory, checkpoint, guard, signals, progress.

:class:`Run` wraps an ASE optimizer's ``irun`` loop. It writes a trajectory
frame every ``traj_interval`` steps and the last, saves checkpoints (every
``checkpoint_interval`` steps or ``checkpoint_seconds``, and at the end),
records (step, energy, fmax) every :data:`HISTORY_EVERY` steps, watches for a
blow-up (:class:`Guard`), turns SIGINT/SIGTERM into a clean stop at the next
step (:class:`StopRequest`) and shows how far fmax has come to its target on a
log scale: a tqdm bar on a terminal, a line on stderr every
:data:`PROGRESS_SECONDS` otherwise.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from ase import Atoms

from . import checkpoint as _checkpoint
from .calculator import fmax as _fmax
from .errors import RelaxDiverged
from .io import AtomicPath

__all__ = ["Run", "Guard", "StopRequest", "MAX_STRETCH", "HISTORY_EVERY", "PROGRESS_SECONDS"]

#: a bond longer than this factor times its rest length stops the run
MAX_STRETCH = 10.0
#: steps between rows of a run's (step, energy, fmax) history (24 bytes a row)
HISTORY_EVERY = 1
#: seconds between progress lines when stderr is not a terminal
PROGRESS_SECONDS = 30.0


class Guard:
    """Watch for NaN/Inf, flying atoms and runaway energy; remember the last good state.

    :meth:`check` raises :class:`~aseleaf.errors.RelaxDiverged` when the
    calculator's last energy or forces are not finite, the energy has risen
    above 100·``|E_0|`` + N (𝒦a³; E_0 the first energy checked), or, every
    :attr:`every` steps, a bond is stretched more than :data:`MAX_STRETCH`
    times its rest length; at those steps the state is also remembered as
    good, and :meth:`restore` puts it back.

    Parameters
    ----------
    atoms : ase.Atoms
        The sheet being relaxed, with its LeafCalculator.
    maxstep : float or None
        The optimizer's step size, quoted in the failure's hint.
    step : int, default 0
        The step of the starting state (the first good one).

    Examples
    --------
    >>> import aseleaf
    >>> atoms = aseleaf.strip(12, 4, "1")
    >>> _ = atoms.get_forces()
    >>> guard = Guard(atoms, maxstep=0.1)
    >>> guard.check(0)
    >>> guard.ok, guard.good[2]
    (True, 0)
    """

    every = 10

    def __init__(self, atoms: Atoms, maxstep: float | None, step: int = 0):
        self.atoms, self.maxstep, self.ok = atoms, maxstep, True
        self.good = (atoms.positions.copy(), atoms.cell.array.copy(), step)  # step: the first
        self.e0: float | None = None

    def check(self, step: int) -> None:
        """Check the calculator's last results at ``step``; RelaxDiverged if they are bad."""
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
        """Put back the last good positions and cell, and its step in ``atoms.info``."""
        self.atoms.positions, self.atoms.cell = self.good[0], self.good[1]
        self.atoms.info["step"] = self.good[2]


class StopRequest:
    """While active, SIGINT and SIGTERM ask the loop to stop at the next step.

    A second signal raises KeyboardInterrupt at once. Outside the main thread
    (where Python cannot install handlers) it does nothing. ``requested`` and
    ``signum`` say whether, and by which signal, a stop was asked for; the old
    handlers are put back on exit.

    Parameters
    ----------
    enabled : bool, default True
        False: a context that installs nothing (``requested`` stays False).

    Examples
    --------
    >>> with StopRequest() as stop:
    ...     stop.requested
    False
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


def open_trajectory(path: str | Path, atoms: Atoms, keep_through: int | None):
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
    with AtomicPath(path) as tmp:
        with Trajectory(str(tmp), "w") as new:
            for frame in kept:
                new.write(frame)
    return Trajectory(str(path), "a", atoms)


def _last_step(path: str | Path) -> int | None:
    """The step of a trajectory's last frame (None: no frame, or none readable)."""
    from ase.io.trajectory import Trajectory

    try:
        with Trajectory(str(path), "r") as traj:
            return traj[-1].info.get("step") if len(traj) else None
    except Exception:
        return None


class _Progress:
    """How far fmax has come to its target on a log scale: a tqdm bar on a terminal (0 % at
    the first step's fmax, 100 % at the target; it holds the best fmax so far), otherwise a
    line on stderr every PROGRESS_SECONDS."""

    #: the bar's resolution: counts from the first fmax to the target
    TICKS = 1000

    def __init__(self, total: int, start: int, enabled: bool | None):
        self.total, self.start, self.bar, self.target = total, start, None, None
        self.enabled = enabled is not False
        self.t0 = self.last = time.perf_counter()
        self.first = self.best = None
        self.terminal = enabled is True or (enabled is None and sys.stderr.isatty())

    def fraction(self, fmax: float) -> float:
        """0 at the first fmax, 1 at the target: log(first/fmax) / log(first/target)."""
        if self.target is None or self.first is None or self.first <= self.target:
            return 1.0 if self.target is not None and fmax < self.target else 0.0
        f = math.log(self.first / max(fmax, 1e-300)) / math.log(self.first / self.target)
        return min(max(f, 0.0), 1.0)

    def tick(self, step: int, energy: float, fmax: float | None) -> None:
        if fmax is None or not self.enabled:
            return
        if self.first is None:
            self.first = self.best = fmax
        self.best = min(self.best, fmax)
        now = time.perf_counter()
        rate = (step - self.start) / max(now - self.t0, 1e-9)
        if self.terminal:
            self._bar_tick(step, energy, fmax, rate)
        elif now - self.last >= PROGRESS_SECONDS:
            print(f"relax: step {step}/{self.total}  E {energy:.8g}  fmax {fmax:.3e} (target "
                  f"{self.target:g}, {100 * self.fraction(self.best):.0f} % of the way on a "
                  f"log scale)  {rate:.1f} steps/s", file=sys.stderr, flush=True)
            self.last = now

    def _bar_tick(self, step: int, energy: float, fmax: float, rate: float) -> None:
        if self.bar is None:
            from tqdm.auto import tqdm

            head = f"relax fmax {self.first:.1e} → {self.target:g} (log scale)"
            self.bar = tqdm(total=self.TICKS, leave=False, miniters=1,
                            bar_format=head + " {percentage:3.0f}%|{bar}| {desc}")
        n = round(self.TICKS * self.fraction(self.best))
        self.bar.set_description_str(f"fmax {fmax:.2e}  E {energy:.6g}  step {step}/"
                                     f"{self.total}  {rate:.0f} steps/s", refresh=False)
        if n > self.bar.n:
            self.bar.update(n - self.bar.n)  # redraws at most every mininterval
        elif time.perf_counter() - self.bar.last_print_t > self.bar.mininterval * 5:
            self.bar.refresh()  # fmax not lower: the step count and fmax still move

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Run:
    """The loop of one relaxation, its files and its safety nets (see the module docstring).

    ``saved`` is a loaded checkpoint to continue from (or None): its step,
    history and the trajectory up to its step are kept. ``started``: the
    ``time.perf_counter()`` this part's wall time counts from (default: now).

    Used as a context manager: entering opens the trajectory (cut back to the
    checkpoint's step on resume) and installs the :class:`StopRequest`;
    :meth:`loop` runs the optimizer; leaving writes the last frame, the final
    checkpoint and, after a :class:`~aseleaf.errors.RelaxDiverged`, restores
    the :class:`Guard`'s last good state.

    Parameters
    ----------
    atoms : ase.Atoms
        The sheet, with its LeafCalculator.
    target : ase.Atoms or ase.filters.Filter
        What the optimizer moves: ``atoms``, or a cell filter when the period
        is free (its ``orig_cell`` goes into the checkpoint).
    opt : ase.optimize.optimize.Optimizer
        The optimizer, on ``target``; restored from ``saved`` if given.
    steps : int
        The step budget, counted from step 0 of the whole run.
    trajectory : str or pathlib.Path, optional
        The .traj to write; None for none.
    traj_interval : int, default 100
        Steps between trajectory frames (the last is written too).
    checkpoint : str or pathlib.Path, optional
        The checkpoint .npz (:func:`aseleaf.checkpoint.save`); None for none.
    checkpoint_interval : int, default 500
        Steps between checkpoints.
    checkpoint_seconds : float or None, default 300.0
        Also a checkpoint once this many seconds have passed since the last.
    meta : dict, optional
        What must match on resume (optimizer, free period, calculator, user).
    progress : bool or None, optional
        Show progress: True, False, or None for a bar on a terminal and lines
        every :data:`PROGRESS_SECONDS` otherwise.
    handle_signals : bool, default True
        Turn SIGINT/SIGTERM into a stop at the next step (:class:`StopRequest`).
    maxstep : float, optional
        The optimizer's step size, for the :class:`Guard`'s messages.
    saved : dict, optional
        A loaded checkpoint to continue from.
    started : float, optional
        The ``time.perf_counter()`` the wall time counts from.
    """

    def __init__(self, atoms: Atoms, target, opt, *, steps: int, trajectory=None,
                 traj_interval: int = 100, checkpoint=None, checkpoint_interval: int = 500,
                 checkpoint_seconds: float | None = 300.0, meta: dict[str, Any] | None = None,
                 progress: bool | None = None, handle_signals: bool = True,
                 maxstep: float | None = None, saved: dict[str, Any] | None = None,
                 started: float | None = None):
        self.atoms, self.target, self.opt, self.steps = atoms, target, opt, steps
        self.start_step = int(saved["step"]) if saved else 0
        self.history = [list(r) for r in saved["history"]] if saved else []
        self.traj_path, self.interval = trajectory, max(1, int(traj_interval))
        self.checkpoint, self.meta = checkpoint, meta or {}
        self.checkpoint_interval = max(1, int(checkpoint_interval))
        self.checkpoint_seconds = checkpoint_seconds
        self.guard = Guard(atoms, maxstep, step=self.start_step)
        self.stop = StopRequest(handle_signals)
        self.progress_flag, self.traj, self.converged = progress, None, False
        self.last_frame: int | None = None  # the step of the last frame written
        self.resumed = saved is not None
        self.wall_before = float(saved.get("wall_s", 0.0)) if saved else 0.0
        self.t0 = time.perf_counter() if started is None else started  # wall_s counts from it
        if saved is not None:
            _checkpoint.restore_optimizer_state(opt, saved["optimizer"])
        opt.nsteps = self.start_step

    def __enter__(self) -> Run:
        self.stop.__enter__()
        if self.traj_path is not None:
            self.traj = open_trajectory(self.traj_path, self.atoms, keep_through=self.start_step
                                        if self.resumed else None)
            if self.resumed:
                self.last_frame = _last_step(self.traj_path)
            self.opt.attach(self.write_frame, interval=self.interval)
        self.progress = _Progress(self.steps, self.start_step, self.progress_flag)
        return self

    def write_frame(self, step: int | None = None) -> None:
        """Write a trajectory frame, its step (default the optimizer's) in ``atoms.info``."""
        self.atoms.info["step"] = self.last_frame = int(self.opt.nsteps if step is None else step)
        self.traj.write(self.atoms)

    def save_checkpoint(self, finished: bool = False) -> None:
        """Save the checkpoint: state, optimizer, history; ``finished`` if the run has ended."""
        _checkpoint.save(self.checkpoint, step=self.opt.nsteps, positions=self.atoms.positions,
                         cell=self.atoms.cell.array, opt=self.opt, meta=self.meta,
                         orig_cell=getattr(self.target, "orig_cell", None),
                         target_steps=self.steps, history=self.history, finished=finished,
                         wall_s=self.wall_s_total)

    @property
    def wall_s_total(self) -> float:
        """Wall time of the whole run: this part and every part it resumed."""
        return self.wall_before + time.perf_counter() - self.t0

    def _record(self, n: int) -> float | None:
        """Append (step, energy, fmax) every HISTORY_EVERY steps; the fmax, or None."""
        if n % HISTORY_EVERY and n != self.start_step:
            return None
        res = self.atoms.calc.results
        f = _fmax(res["forces"])
        if not self.history or self.history[-1][0] < n:
            self.history.append([n, float(res["energy"]), f])
        return f

    def loop(self, fmax: float) -> bool:
        """Run the optimizer to ``fmax`` or the step budget; whether it converged."""
        last_save = time.perf_counter()
        self.progress.target = fmax
        for converged in self.opt.irun(fmax=fmax, steps=max(0, self.steps - self.start_step)):
            n = self.opt.nsteps
            self.guard.check(n)
            f = self._record(n)
            self.converged = bool(converged)
            if converged or self.stop.requested:
                break
            self.progress.tick(n, float(self.atoms.calc.results["energy"]), f)
            if self.checkpoint is not None and self.start_step < n < self.steps and (
                    n % self.checkpoint_interval == 0 or (
                        self.checkpoint_seconds is not None
                        and time.perf_counter() - last_save > self.checkpoint_seconds)):
                self.save_checkpoint()
                last_save = time.perf_counter()
        return self.converged

    def __exit__(self, exc_type, exc, tb):
        self.progress.close()
        if isinstance(exc, RelaxDiverged):
            self.guard.restore()
            if self.traj is not None and self.last_frame != self.guard.good[2]:
                self.write_frame(step=self.guard.good[2])  # unless it is the last frame
        n = int(self.opt.nsteps)
        if exc_type is None:
            res = self.atoms.calc.results
            if "forces" in res and (not self.history or self.history[-1][0] < n):
                self.history.append([n, float(res["energy"]), _fmax(res["forces"])])
        if self.traj is not None:
            if exc_type is None and n % self.interval != 0 and self.guard.ok:
                self.write_frame()  # the last step was not written
            self.traj.close()
        if exc_type is None and self.checkpoint is not None:
            self.save_checkpoint(finished=self.converged or n >= self.steps)
        self.stop.__exit__(exc_type, exc, tb)
        return False
