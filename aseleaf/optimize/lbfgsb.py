"""LBFGSB: SciPy's L-BFGS-B driven one force call at a time from ASE's step loop.

SciPy's L-BFGS-B (Byrd, Lu, Nocedal & Zhu 1995, the C port of SciPy ≥ 1.15)
is a reverse-communication routine, private to SciPy (:func:`_setulb` says
why no public API serves, and checks the signature): ``setulb`` returns
whenever it wants the energy and gradient at a new point x, and keeps
everything else — the limited-memory history, the line search's bracket, its
counters — in a few flat arrays. :class:`LBFGSB` is an :class:`ase.optimize.Optimizer` whose
``step()`` hands ``setulb`` the energy and gradient ASE has just computed and
moves the atoms to the next point it asks for, so each ASE step is one
calculator call:

* the line search (Moré–Thuente, strong Wolfe conditions) keeps the energy
  going down from one accepted iterate to the next; its trial points are
  ordinary steps, and the run stops at the first point whose forces are all
  below ``fmax`` (ASE's criterion, not L-BFGS-B's own, which is switched off);
* the whole state is plain NumPy arrays (``x``, ``f``, ``g``, ``wa``,
  ``iwa``, ``task``, ``lsave``, ``isave``, ``dsave``, ...), so
  :mod:`aseleaf.checkpoint` saves and restores it exactly and a resumed run
  follows the uninterrupted one step for step;
* it runs on anything ASE can optimize, e.g. ``FrechetCellFilter`` for a free
  period;
* if the line search gives up (rounding near a minimum, or an energy that is
  not smooth), the history is dropped and L-BFGS-B starts afresh from the
  current point, which is also what a new run from there would do.

``memory`` (m) is the number of correction pairs; each costs 2·3N doubles.
"""

from __future__ import annotations

import numpy as np
from ase.optimize.optimize import Optimizer

from .base import OneCallOptimizer

__all__ = ["LBFGSB"]

# setulb's task codes (scipy/optimize/__lbfgsb.c)
_START, _NEW_X, _FG, _CONVERGENCE = 0, 1, 3, 4
#: the signature SciPy's C port has had since 1.15.0 (pyproject pins scipy>=1.15), read
#: from the routine's docstring; SciPy < 1.15 had the Fortran routine, with other arrays
_SETULB = "setulb(m,x,l,u,nbd,f,g,factr,pgtol,wa,iwa,task,lsave,isave,dsave,maxls,ln_task)"


def _setulb():
    """SciPy's private ``scipy.optimize._lbfgsb.setulb``, checked to have :data:`_SETULB`.

    Private, because SciPy's public L-BFGS-B (``minimize(method="L-BFGS-B")``,
    ``fmin_l_bfgs_b``) owns the loop: it calls the function for each energy and
    gradient and returns at the end, so it cannot take one step from ASE's step
    loop and hand the run back (short of a thread per run, or restarting it each
    step, which drops its history), nor give out its state for a checkpoint.
    ``_minimize_lbfgsb`` drives this same routine by reverse communication.
    """
    from scipy.optimize import _lbfgsb

    doc = (getattr(_lbfgsb.setulb, "__doc__", None) or "").strip()
    if not doc.startswith(_SETULB):
        import scipy

        raise ImportError(f"LBFGSB drives SciPy's private _lbfgsb.{_SETULB}; SciPy "
                          f"{scipy.__version__} has {doc.splitlines()[0] if doc else 'none'}")
    return _lbfgsb.setulb


class LBFGSB(OneCallOptimizer):
    """L-BFGS-B (SciPy's ``setulb``) as an ASE optimizer; see the module docstring.

    Parameters
    ----------
    atoms : Atoms or a filter
        What to optimize (``atoms.__ase_optimizable__()``).
    memory : int
        Correction pairs kept (m of L-BFGS-B).
    maxls : int
        Most energy evaluations per line search before L-BFGS-B restarts.
    maxstep : float or None
        Accepted for :func:`aseleaf.relax`'s sake and unused: the line search
        sets the step length.
    restart, logfile, trajectory, append_trajectory, **kwargs
        As for :class:`ase.optimize.optimize.Optimizer` (``restart`` files are
        not supported; :func:`aseleaf.relax` checkpoints instead).
    """

    defaults = {**Optimizer.defaults, "memory": 20, "maxls": 20}

    def __init__(self, atoms, restart=None, logfile="-", trajectory=None,
                 memory: int | None = None, maxls: int | None = None,
                 maxstep: float | None = None, **kwargs):
        self.memory = int(self.defaults["memory"] if memory is None else memory)
        self.maxls = int(self.defaults["maxls"] if maxls is None else maxls)
        if self.memory < 1 or self.maxls < 1:
            raise ValueError(f"memory and maxls must be ≥ 1, got {self.memory}, {self.maxls}")
        self.maxstep = maxstep
        self._call = _setulb()
        self._no_bounds: tuple[np.ndarray, np.ndarray] | None = None
        super().__init__(atoms, restart=restart, logfile=logfile, trajectory=trajectory,
                         **kwargs)

    def initialize(self) -> None:
        n, m = self.optimizable.ndofs(), self.memory
        self.x = np.zeros(n)
        self.f = np.zeros(())
        self.g = np.zeros(n)
        self.wa = np.zeros(2 * m * n + 5 * n + 11 * m * m + 8 * m)
        self.iwa = np.zeros(3 * n, dtype=np.int32)
        self.task = np.zeros(2, dtype=np.int32)
        self.ln_task = np.zeros(2, dtype=np.int32)
        self.lsave = np.zeros(4, dtype=np.int32)
        self.isave = np.zeros(44, dtype=np.int32)
        self.dsave = np.zeros(29)
        self.restarts = 0

    def read(self):
        raise NotImplementedError("LBFGSB keeps no restart file; use aseleaf.relax(checkpoint=)")

    def _bounds(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """No bounds: nbd = 0 everywhere (l and u are then never read); a tuple, not state."""
        if self._no_bounds is None or len(self._no_bounds[0]) != n:
            self._no_bounds = (np.zeros(n, dtype=np.int32), np.zeros(n))
        return self._no_bounds

    def _setulb_call(self) -> None:
        nbd, lu = self._bounds(len(self.x))
        self._call(self.memory, self.x, lu, lu, nbd, self.f, self.g, 0.0, 0.0, self.wa,
                   self.iwa, self.task, self.lsave, self.isave, self.dsave, self.maxls,
                   self.ln_task)

    def _start(self) -> None:
        """(Re)start L-BFGS-B at the current point: no history, a steepest-descent step next."""
        for arr in (self.wa, self.iwa, self.task, self.ln_task, self.lsave, self.isave,
                    self.dsave):
            arr[...] = 0
        self.x[:] = self.optimizable.get_x()
        self._setulb_call()  # START -> FG at x itself, whose energy and gradient we have

    def step(self, f=None) -> None:
        """Hand ``setulb`` the energy and gradient here; move to the next point it asks for.

        Parameters
        ----------
        f : array (N, 3) or (3N,), optional
            The forces at the current point, as ASE's ``step(f)`` takes them;
            None: the optimizable's (what ASE's step loop passes).
        """
        gradient = self.gradient(f)
        if self.task[0] == _START:
            self._start()
        for _ in range(3):
            self.f[...] = self.optimizable.get_value()
            self.g[:] = gradient
            self._setulb_call()
            while self.task[0] == _NEW_X:
                self._setulb_call()
            if self.task[0] == _FG:
                self.optimizable.set_x(self.x)
                return
            # CONVERGENCE (no decrease at all), or the line search gave up: start afresh here
            self.restarts += 1
            self._start()
        # three fresh starts in one step made no move: stay put (ASE's fmax decides the rest)
