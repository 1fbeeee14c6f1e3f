"""LBFGSB: SciPy's L-BFGS-B driven one force call at a time from ASE's step loop.

SciPy's L-BFGS-B (Byrd, Lu, Nocedal & Zhu 1995, the C port of SciPy ≥ 1.15)
is a reverse-communication routine: ``setulb`` returns whenever it wants the
energy and gradient at a new point x, and keeps everything else — the
limited-memory history, the line search's bracket, its counters — in a few
flat arrays. :class:`LBFGSB` is an :class:`ase.optimize.Optimizer` whose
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

import os

import numpy as np
from ase.optimize.optimize import DEFAULT_MAX_STEPS, OptimizableAtoms, Optimizer
from ase.utils.abc import Optimizable
from numba import njit

from ._kernels import max_norm2

__all__ = ["OneCallOptimizer", "LBFGSB", "LeafLBFGS"]

# setulb's task codes (scipy/optimize/__lbfgsb.c)
_START, _NEW_X, _FG, _CONVERGENCE = 0, 1, 3, 4


def _setulb():
    from scipy.optimize import _lbfgsb

    return _lbfgsb.setulb


class OneCallOptimizer(Optimizer):
    """An ASE Optimizer whose step loop asks for the energy and forces once per step.

    ASE's ``Dynamics.irun`` fetches the gradient three times a step (log,
    step, convergence), each a state check of the calculator; here it is
    fetched once and handed to ``step(gradient)``. Logging, observers,
    ``trajectory=``, ``fmax`` and ``steps`` behave as in ASE.
    """

    def irun(self, fmax: float = 0.05, steps: int = DEFAULT_MAX_STEPS):
        """ASE's step loop (``Dynamics.irun``), asking the calculator once per step, not thrice."""
        self.fmax = fmax
        self.max_steps = self.nsteps + steps
        gradient = self.optimizable.get_gradient()
        if self.nsteps == 0:
            self.log(gradient)
            if self.trajectory is None or self._traj_is_empty():
                self.call_observers()
        converged = self.gradient_converged(gradient)
        yield converged
        while not converged and self.nsteps < self.max_steps:
            self._fresh = True  # the calculator's results belong to this gradient
            self.step(gradient)
            self._fresh = False
            self.nsteps += 1
            gradient = self.optimizable.get_gradient()
            self.log(gradient)
            self.call_observers()
            converged = self.gradient_converged(gradient)
            yield converged

    def gradient_converged(self, gradient) -> bool:
        """ASE's test, max over atoms of |gradient| < fmax, by one compiled pass."""
        if type(self.optimizable).gradient_norm is not Optimizable.gradient_norm:
            return super().gradient_converged(gradient)
        g = np.ascontiguousarray(gradient, dtype=np.float64).reshape(-1)
        return bool(np.sqrt(max_norm2(g)) < self.fmax)

    def run(self, fmax: float = 0.05, steps: int = DEFAULT_MAX_STEPS) -> bool:
        converged = False
        for c in self.irun(fmax=fmax, steps=steps):
            converged = bool(c)
        return converged

    def value(self) -> float:
        """The energy at the current point, without another state check when it is known.

        Inside :meth:`irun`'s step the calculator has just computed the forces
        at this very point, so for plain Atoms its ``results`` hold the
        energy; anything else (filters, other callers) asks the optimizable.
        """
        opt = self.optimizable
        if getattr(self, "_fresh", False) and type(opt) is OptimizableAtoms:
            key = "free_energy" if opt._use_force_consistent_energy else "energy"
            value = getattr(opt.atoms.calc, "results", {}).get(key)
            if value is not None:
                return float(value)
        return float(opt.get_value())

    def log(self, gradient) -> None:
        """ASE's log line, skipped without a log (ASE computes fmax and E even for os.devnull)."""
        logfile = self.logfile
        if logfile is not None and getattr(logfile, "name", None) != os.devnull:
            Optimizer.log(self, gradient)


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

    def step(self, gradient=None) -> None:
        if gradient is None:
            gradient = self.optimizable.get_gradient()
        if self.task[0] == _START:
            self._start()
        for _ in range(3):
            self.f[...] = self.value()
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


# ---------------------------------------------------------------------------
# LeafLBFGS: the two-loop recursion on preallocated history, in Numba

@njit(cache=True, fastmath=True)
def _two_loop(g_n, s_mn, y_mn, rho_m, alpha_m, k, head, gamma, d_n):  # pragma: no cover
    """d = −H g by the two-loop recursion over the k ≥ 1 newest pairs (ring ending at head−1).

    Fused: each pass over n updates the vector with one pair and takes the
    dot product the next pair needs, so every history row is read twice in
    all. Returns (d·g, max over atoms of |d_atom|²) for the line search.
    """
    m, n = s_mn.shape
    i = (head - 1) % m
    a = 0.0
    for t in range(n):
        d_n[t] = g_n[t]
        a += s_mn[i, t] * g_n[t]
    a *= rho_m[i]
    for c in range(k):                      # newest to oldest: q -= a_i y_i
        i = (head - 1 - c) % m
        alpha_m[i] = a
        nxt = 0.0
        if c + 1 < k:                       # and s_next · q for the next pair
            j = (head - 2 - c) % m
            for t in range(n):
                q = d_n[t] - a * y_mn[i, t]
                d_n[t] = q
                nxt += s_mn[j, t] * q
            a = rho_m[j] * nxt
        else:                               # the oldest: scale by γ, and y_i · r
            for t in range(n):
                r = gamma * (d_n[t] - a * y_mn[i, t])
                d_n[t] = r
                nxt += y_mn[i, t] * r
            b = rho_m[i] * nxt
    dg = 0.0
    big = 0.0
    for c in range(k - 1, -1, -1):          # oldest to newest: r += (a_i − b_i) s_i
        i = (head - 1 - c) % m
        coef = alpha_m[i] - b
        if c > 0:
            j = (head - c) % m
            nxt = 0.0
            for t in range(n):
                r = d_n[t] + coef * s_mn[i, t]
                d_n[t] = r
                nxt += y_mn[j, t] * r
            b = rho_m[j] * nxt
        else:                               # the newest: negate, d·g and the longest move
            for t in range(0, n, 3):
                r2 = 0.0
                for u in range(t, min(t + 3, n)):
                    r = -(d_n[u] + coef * s_mn[i, u])
                    d_n[u] = r
                    dg += r * g_n[u]
                    r2 += r * r
                big = max(big, r2)
    return dg, big


@njit(cache=True)
def _push_pair(x_n, x0_n, g_n, g0_n, s_n, y_n):  # pragma: no cover
    """s = x − x0, y = g − g0 into the ring's rows; returns (s·y, y·y)."""
    sy = yy = 0.0
    for t in range(len(x_n)):
        s = x_n[t] - x0_n[t]
        y = g_n[t] - g0_n[t]
        s_n[t] = s
        y_n[t] = y
        sy += s * y
        yy += y * y
    return sy, yy


@njit(cache=True)
def _trial(x0_n, d_n, stp, x_n):  # pragma: no cover
    """x = x0 + stp·d."""
    for t in range(len(x_n)):
        x_n[t] = x0_n[t] + stp * d_n[t]


class LeafLBFGS(OneCallOptimizer):
    """L-BFGS with the two-loop recursion on preallocated history and a backtracking line search.

    Each ASE step is one energy and force call at a trial point
    x = x₀ + α d, d = −H g₀ the L-BFGS direction from the last accepted
    point x₀. A trial is accepted when the energy went down enough (Armijo,
    E ≤ E₀ + c₁ α d·g₀, allowing rounding of a few ulps of E₀); then the pair
    (s, y) = (x − x₀, g − g₀) enters the history (if s·y > 0) and a new
    direction is taken with α = 1, cut so no atom moves more than
    ``maxstep``. Otherwise α shrinks by cubic interpolation (to 0.1–0.5 of
    itself); after ``maxls`` shrinks in a row the history is dropped and the
    search restarts along −g₀/``alpha``. The energy of accepted points never
    rises (beyond rounding).

    The history is two preallocated (m, 3N) arrays used as a ring; the
    recursion and the updates are Numba loops. All state is NumPy arrays and
    numbers, so :mod:`aseleaf.checkpoint` saves it exactly.

    Parameters
    ----------
    atoms : Atoms or a filter (e.g. ``FrechetCellFilter``)
    memory : int
        m, the correction pairs kept.
    maxstep : float
        Largest distance any atom moves in one trial (units of a).
    alpha : float
        1/H₀ for the first step and after a restart (ASE's LBFGS default 70).
    c1 : float
        Armijo constant.
    maxls : int
        Shrinks of α in a row before the history is dropped.
    restart, logfile, trajectory, **kwargs
        As for :class:`ase.optimize.optimize.Optimizer` (no restart files:
        :func:`aseleaf.relax` checkpoints instead).
    """

    defaults = {**Optimizer.defaults, "memory": 10, "alpha": 70.0, "c1": 1e-4, "maxls": 20}

    def __init__(self, atoms, restart=None, logfile="-", trajectory=None,
                 memory: int | None = None, maxstep: float | None = None,
                 alpha: float | None = None, c1: float | None = None, maxls: int | None = None,
                 **kwargs):
        d = self.defaults
        self.memory = int(d["memory"] if memory is None else memory)
        self.maxstep = float(d["maxstep"] if maxstep is None else maxstep)
        self.alpha = float(d["alpha"] if alpha is None else alpha)
        self.c1 = float(d["c1"] if c1 is None else c1)
        self.maxls = int(d["maxls"] if maxls is None else maxls)
        if self.memory < 1 or self.maxls < 1 or not (self.maxstep > 0 and self.alpha > 0):
            raise ValueError("memory, maxls, maxstep and alpha must be positive")
        super().__init__(atoms, restart=restart, logfile=logfile, trajectory=trajectory,
                         **kwargs)

    def initialize(self) -> None:
        n, m = self.optimizable.ndofs(), self.memory
        self.s = np.zeros((m, n))
        self.y = np.zeros((m, n))
        self.rho = np.zeros(m)
        self.yy = np.zeros(m)
        self._alpha_m = np.zeros(m)
        self.x0, self.g0, self.d, self.x = (np.zeros(n) for _ in range(4))
        self.k = self.head = 0          # pairs held; ring slot of the next pair
        self.f0 = self.dg0 = self.stp = 0.0
        self.searching = False          # a trial point is out and waiting for its energy
        self.nls = 0                    # shrinks of α in this line search
        self.restarts = 0

    def read(self):
        raise NotImplementedError("LeafLBFGS keeps no restart file; use aseleaf.relax(checkpoint=)")

    def step(self, gradient=None) -> None:
        if gradient is None:
            gradient = self.optimizable.get_gradient()
        g = np.ascontiguousarray(gradient, dtype=np.float64)
        f = self.value()
        tol = 4 * np.finfo(float).eps * abs(self.f0)
        if not self.searching:                       # the first step: x0 is here
            self.x0[:] = self.optimizable.get_x()
            self._accept(f, g, pair=False)
        elif f <= self.f0 + self.c1 * self.stp * self.dg0 + tol:
            self._accept(f, g, pair=True)
        else:
            self._shrink(f, g)
        self.optimizable.set_x(self.x)

    def _accept(self, f: float, g: np.ndarray, pair: bool) -> None:
        """Make the trial point x₀ and send out the first trial along a new direction."""
        if pair:
            i = self.head
            sy, yy = _push_pair(self.x, self.x0, g, self.g0, self.s[i], self.y[i])
            if sy > 0 and yy > 0:
                self.rho[i] = 1.0 / sy
                self.yy[i] = yy
                self.head, self.k = (i + 1) % self.memory, min(self.k + 1, self.memory)
            self.x0[:] = self.x
        self.f0 = f
        self.g0[:] = g
        self._direction()

    def _direction(self) -> None:
        if self.k:
            i = (self.head - 1) % self.memory
            gamma = 1.0 / (self.rho[i] * self.yy[i])   # s·y / y·y of the newest pair
            self.dg0, big = _two_loop(self.g0, self.s, self.y, self.rho, self._alpha_m, self.k,
                                      self.head, gamma, self.d)
        if not self.k or not self.dg0 < 0:          # no history, or not downhill: restart
            self.k = 0
            np.multiply(self.g0, -1.0 / self.alpha, out=self.d)
            self.dg0 = float(np.dot(self.d, self.g0))
            big = max_norm2(self.d)
        longest = float(np.sqrt(big))
        self.stp = min(1.0, self.maxstep / longest) if longest > 0 else 1.0
        _trial(self.x0, self.d, self.stp, self.x)
        self.searching, self.nls = True, 0

    def _shrink(self, f: float, g: np.ndarray) -> None:
        """The trial raised the energy too much: a shorter one along d, or a restart."""
        self.nls += 1
        if self.nls > self.maxls:
            self.restarts += 1
            self.k = 0
            self._direction()
            return
        a, f0, df0 = self.stp, self.f0, self.dg0
        dfa = float(np.dot(g, self.d))
        # the cubic through (0, f0, df0) and (a, f, dfa); its minimiser, kept in [0.1a, 0.5a]
        d1 = df0 + dfa - 3 * (f0 - f) / a
        disc = d1 * d1 - df0 * dfa
        new = 0.5 * a
        if disc >= 0 and np.isfinite(disc):
            d2 = np.sqrt(disc)
            den = dfa - df0 + 2 * d2
            if den != 0:
                new = a - a * (dfa + d2 - d1) / den
        if not np.isfinite(new):
            new = 0.5 * a
        self.stp = min(max(new, 0.1 * a), 0.5 * a)
        _trial(self.x0, self.d, self.stp, self.x)
