"""LeafNewton: LeafLBFGS far from a minimum, Newton on the exact Hessian near it.

Measured on the quick Fig. `Membrane_setup` sheet (4,800 atoms): from the
waves start LeafLBFGS reaches fmax 1e-3 in 4,148 steps and 1e-4 in 15,139;
Newton steps on the exact Hessian (:mod:`aseleaf.hessian`), shifted to be
positive definite, crawl while the state is still far from a minimum (300
steps from the fmax 1e-3 state gained 0.3 𝒦a³ and left fmax at 5e-2, the
Hessian indefinite), and converge quadratically once it is near one (7
steps from the 1e-4 state to fmax 2e-11). So the cheap L-BFGS steps do the
descent and Newton the finish; what decides when to switch is whether the
Hessian is positive definite, tried (one factorisation) whenever fmax is
below ``newton_fmax`` and the last try is ``retry`` steps back.

Each ASE step is one energy and force call, as in LeafLBFGS. In the Newton
phase a direction is d = −(H + μI)⁻¹g at the last accepted point, μ = shift
(in units of 2𝒦/a, the stiffness scale of a bond) raised tenfold until the
factor is positive definite, and lowered tenfold after each full step; the
trial is x₀ + αd with LeafLBFGS's Armijo test and cubic backtracking. After
``maxls`` shrinks μ is raised and a new direction taken; beyond ``max_shift``
(the Hessian has negative curvature that large, so the state is not near a
minimum) the run returns to L-BFGS. The factor is rebuilt from the accepted
point whenever it is needed, so the state that a checkpoint saves is that of
LeafLBFGS plus a few numbers, and a resumed run follows the uninterrupted
one step for step.
"""

from __future__ import annotations

import numpy as np

from .._kernels import max_norm2
from . import LeafLBFGS, _trial

__all__ = ["LeafNewton"]


class LeafNewton(LeafLBFGS):
    """LeafLBFGS with a Newton finish on the exact sparse Hessian (module docstring).

    Parameters
    ----------
    atoms : Atoms with a LeafCalculator
        Plain Atoms (no constraints, no filter) get the Newton phase; anything
        else runs as LeafLBFGS.
    newton_fmax : float
        Below this fmax a Newton phase is tried.
    shift : float
        The smallest μ, relative to 2𝒦/a.
    max_shift : float
        The largest μ (relative) before the run returns to L-BFGS.
    retry : int
        Steps after a failed try before the next.
    newton_maxls : int
        Shrinks of a Newton step before μ is raised.
    solver : str or None
        The sparse Cholesky back end (:mod:`aseleaf.cholesky`); None: the fastest installed.
    memory, maxstep, alpha, c1, maxls, history, restart, logfile, trajectory, **kwargs
        As for :class:`~aseleaf.optimize.LeafLBFGS`.
    """

    defaults = {**LeafLBFGS.defaults, "newton_fmax": 1e-2, "shift": 1e-9, "max_shift": 1e-3,
                "retry": 500, "newton_maxls": 8}

    def __init__(self, atoms, restart=None, logfile="-", trajectory=None,
                 newton_fmax: float | None = None, shift: float | None = None,
                 max_shift: float | None = None, retry: int | None = None,
                 newton_maxls: int | None = None, solver: str | None = None, **kwargs):
        d = self.defaults
        self.newton_fmax = float(d["newton_fmax"] if newton_fmax is None else newton_fmax)
        self.shift = float(d["shift"] if shift is None else shift)
        self.max_shift = float(d["max_shift"] if max_shift is None else max_shift)
        self.retry = int(d["retry"] if retry is None else retry)
        self.newton_maxls = int(d["newton_maxls"] if newton_maxls is None else newton_maxls)
        if not (0 < self.shift <= self.max_shift) or self.newton_fmax < 0 or self.retry < 0:
            raise ValueError("need 0 < shift ≤ max_shift, newton_fmax ≥ 0 and retry ≥ 0; got "
                             f"{self.shift}, {self.max_shift}, {self.newton_fmax}, {self.retry}")
        from ..cholesky import Cholesky

        self._solver = Cholesky(solver)
        super().__init__(atoms, restart=restart, logfile=logfile, trajectory=trajectory,
                         **kwargs)

    def initialize(self) -> None:
        super().initialize()
        self.phase = 0              # 0: L-BFGS, 1: Newton
        self.mu = 0.0               # the shift of the last Newton direction (relative)
        self.next_try = 0           # the step from which a Newton phase may be tried
        self.newton_steps = 0       # Newton directions taken
        self.factorizations = 0     # factorisations, failed ones included
        self.fallbacks = 0          # returns from Newton to L-BFGS

    # -- the Hessian ---------------------------------------------------------------
    def _hessian_available(self) -> bool:
        return self._plain_atoms() is not None

    def _hessian_at(self, x: np.ndarray):
        from ..hessian import bond_pattern, hessian

        atoms = self.optimizable.atoms
        calc = atoms.calc
        pattern = getattr(self, "_hessian_pattern", None)
        if pattern is None or pattern.n_atoms != len(atoms):
            pattern = self._hessian_pattern = bond_pattern(calc.lattice)
            self._hessian_data = pattern.empty()
        return hessian(calc, atoms, pattern=pattern, out=self._hessian_data,
                       positions=x.reshape(-1, 3))

    def _stiffness(self) -> float:
        p = self.optimizable.atoms.calc.parameters
        return 2.0 * p["K"] / p["sheet"].get("a", 1.0)

    # -- directions ----------------------------------------------------------------
    def _direction(self, new: int = -1) -> None:
        if self._newton_ready() and self._newton_direction(self.mu if self.phase else
                                                           self.shift):
            return
        super()._direction(new)

    def _newton_ready(self) -> bool:
        if not self._hessian_available():
            return False
        if self.phase == 1:
            return True
        return (self.nsteps >= self.next_try
                and np.sqrt(max_norm2(self.g0)) < self.newton_fmax)

    def _newton_direction(self, mu: float) -> bool:
        """A Newton trial from x₀ with the smallest μ ≥ ``mu`` that factors; False: none."""
        h = self._hessian_at(self.x0)
        scale = self._stiffness()
        mu = max(mu, self.shift)
        while True:
            self.factorizations += 1
            if self._solver.factor(h, mu * scale):
                break
            mu *= 10.0
            if mu > self.max_shift:
                return self._leave_newton()
        d = -self._solver.solve(self.g0)
        dg = float(d @ self.g0)
        if not dg < 0:
            return self._leave_newton()
        self.phase, self.mu, self.k = 1, mu, 0   # the L-BFGS history starts afresh after
        self.newton_steps += 1
        self.d[:] = d
        self.dg0 = dg
        longest = float(np.sqrt(max_norm2(d)))
        self.stp = min(1.0, self.maxstep / longest) if longest > 0 else 1.0
        _trial(self.x0, self.d, self.stp, self.x)
        self.searching, self.nls = True, 0
        return True

    def _leave_newton(self) -> bool:
        """Back to (or on with) L-BFGS; a history dropped in the Newton phase starts afresh."""
        if self.phase == 1:
            self.fallbacks += 1
            self.k = 0
        self.phase = 0
        self.next_try = self.nsteps + self.retry
        return False

    def _accept(self, f: float, g: np.ndarray, pair: bool) -> None:
        if self.phase == 1 and self.nls == 0 and self.stp == 1.0:
            self.mu = max(self.mu / 10.0, self.shift)  # a full step taken: trust it more
        super()._accept(f, g, pair)

    def _shrink(self, f: float, g: np.ndarray) -> None:
        if self.phase == 1 and self.nls + 1 > self.newton_maxls:
            self.nls = 0
            if self._newton_direction(10.0 * self.mu):
                return
            super()._direction()
            return
        super()._shrink(f, g)
