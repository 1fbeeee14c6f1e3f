"""OneCallOptimizer: an ASE Optimizer whose step loop asks for the energy and forces once a step.

The base of aseleaf's own optimizers (:mod:`aseleaf.optimize.lbfgsb`,
:mod:`aseleaf.optimize.lbfgs`, :mod:`aseleaf.optimize.newton`).
"""

from __future__ import annotations

import os

import numpy as np
from ase.optimize.optimize import DEFAULT_MAX_STEPS, OptimizableAtoms, Optimizer
from ase.utils.abc import Optimizable

from ..kernels.arrays import max_norm2

__all__ = ["OneCallOptimizer"]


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
        gradient = self.gradient()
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
            gradient = self.gradient()
            self.log(gradient)
            self.call_observers()
            converged = self.gradient_converged(gradient)
            yield converged

    def _plain_atoms(self):
        """The Atoms when the optimizable is plain Atoms, unconstrained, under a LeafCalculator."""
        from ..calculator import LeafCalculator

        opt = self.optimizable
        if type(opt) is OptimizableAtoms and not opt.atoms.constraints and isinstance(
                opt.atoms.calc, LeafCalculator):
            return opt.atoms
        return None

    def gradient(self) -> np.ndarray:
        """−F flat, as ``optimizable.get_gradient()``; for plain Atoms without its two copies.

        ASE copies the calculator's forces and then negates the copy into a
        new array (3N doubles allocated twice a step); here the negation goes
        straight into one buffer, overwritten at the next call (steps copy
        what they keep). A LeafCalculator computes the forces with the energy,
        so asking for the energy runs the calculation when the state changed.
        """
        atoms = self._plain_atoms()
        if atoms is None:
            return self.optimizable.get_gradient()
        atoms.calc.get_property("energy", atoms)
        forces = atoms.calc.results["forces"].reshape(-1)
        buf = getattr(self, "_gradient_buf", None)
        if buf is None or len(buf) != len(forces):
            buf = self._gradient_buf = np.empty(len(forces))
        return np.negative(forces, out=buf)

    def set_x(self, x: np.ndarray) -> None:
        """``optimizable.set_x(x)``; for plain Atoms one copy into the positions, not two."""
        atoms = self._plain_atoms()
        if atoms is None:
            self.optimizable.set_x(x)
        else:
            np.copyto(atoms.arrays["positions"], x.reshape(-1, 3))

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
        """ASE's log line, skipped without a log (ASE computes fmax and E even for none).

        ASE ≥ 3.24 wraps the logfile in a ``Log`` whose target is ``_logfile``:
        None, or os.devnull, means nothing is written and nothing is computed.
        """
        target = getattr(self.logfile, "_logfile", self.logfile)
        if target is not None and getattr(target, "name", target) != os.devnull:
            Optimizer.log(self, gradient)
