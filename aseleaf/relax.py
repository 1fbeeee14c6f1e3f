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

from .errors import InputError

__all__ = ["OPTIMIZERS", "RelaxResult", "relax", "initial_positions", "BFGS_MAX_ATOMS"]

OPTIMIZERS = ("FIRE", "FIRE2", "LBFGS", "PreconLBFGS", "BFGS")
#: BFGS keeps a dense 3N×3N Hessian; above this many atoms it is refused.
BFGS_MAX_ATOMS = 3000
INITIALS = ("current", "flat", "analytic")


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
    oscillating solution Eq. `vectors` of Sec. VIII for a linear metric), an
    Atoms, or a trajectory path (its last frame).
    """
    from .lattice import SheetSpec, flat_positions

    calc = atoms.calc
    if isinstance(initial, str) and initial not in INITIALS and not (
            initial.endswith(".traj") or Path(initial).exists()):
        raise InputError(f"initial must be one of {', '.join(INITIALS)}, an Atoms or a .traj "
                         f"path; got {initial!r}")
    if isinstance(initial, Atoms | str | Path) and not (isinstance(initial, str)
                                                        and initial in INITIALS):
        if not isinstance(initial, Atoms):
            from .io import load

            initial = load(initial)
        if len(initial) != len(atoms):
            raise InputError(f"the initial shape has {len(initial)} atoms; the sheet has "
                             f"{len(atoms)}")
        return initial.positions.copy(), initial.cell.array.copy(), "given"
    if initial == "current":
        return atoms.positions.copy(), atoms.cell.array.copy(), "current"
    spec = SheetSpec(**calc.parameters["sheet"])
    X_i3 = calc.lattice.material_i3
    cell = atoms.cell.array.copy()
    if initial == "flat":
        spec_now = _with_period(spec, atoms)
        return flat_positions(spec_now, X_i3, noise=noise, seed=seed), cell, "flat"
    if initial == "analytic":
        from .analytic import sheet_start

        return sheet_start(atoms), cell, "analytic"
    raise InputError(f"initial must be one of {', '.join(INITIALS)}, an Atoms or a .traj path; "
                     f"got {initial!r}")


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
    traj_interval: int = 10,
    progress: bool | None = None,
) -> RelaxResult:
    """Relax ``atoms`` (its LeafCalculator attached) until every force is below ``fmax``.

    ``free_period`` lets λ = cell[0,0] relax too, through
    ``FrechetCellFilter(atoms, mask=[1, 0, 0, 0, 0, 0])``. The trajectory (every
    ``traj_interval`` steps and the last) holds the real Atoms with calculator
    parameters, so :func:`aseleaf.load` rebuilds it. ``progress`` shows a tqdm
    bar (default: when stderr is a terminal). Returns a :class:`RelaxResult`;
    ``atoms`` is left at the relaxed shape.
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
    opt_class = _optimizer_class(optimizer, len(atoms))
    pos, cell, label = initial_positions(atoms, initial, seed=seed, noise=noise)
    atoms.cell = cell
    atoms.positions = pos

    target = atoms
    if free_period:
        from ase.filters import FrechetCellFilter

        target = FrechetCellFilter(atoms, mask=[1, 0, 0, 0, 0, 0])
    kwargs: dict[str, Any] = {"logfile": str(logfile) if logfile is not None else None}
    if maxstep is not None:
        kwargs["maxstep"] = maxstep
    if optimizer == "PreconLBFGS":
        kwargs["variable_cell"] = free_period

    traj = None
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"), opt_class(target, **kwargs) as opt:
        if trajectory is not None:
            from ase.io.trajectory import Trajectory

            traj = Trajectory(str(trajectory), "w", atoms)
            opt.attach(traj.write, interval=max(1, int(traj_interval)), atoms=atoms)
        bar = _progress_bar(steps, progress)
        if bar is not None:
            opt.attach(lambda: _tick(bar, opt, target), interval=1)
        try:
            converged = bool(opt.run(fmax=fmax, steps=steps))
        finally:
            if bar is not None:
                bar.close()
            nsteps = int(opt.nsteps)
            if traj is not None:
                if nsteps % max(1, int(traj_interval)) != 0:  # the last step was not written
                    traj.write(atoms)
                traj.close()
    wall = time.perf_counter() - t0
    forces = atoms.get_forces()
    lat = atoms.calc.lattice
    return RelaxResult(
        energy=float(atoms.get_potential_energy()),
        fmax=float(np.sqrt((forces**2).sum(axis=1)).max()),
        steps=nsteps,
        converged=converged,
        wall_s=wall,
        period=float(atoms.cell[0, 0]) if atoms.pbc[0] else None,
        n_atoms=len(atoms),
        n_bonds=lat.n_bonds,
        optimizer=optimizer,
        initial=label,
        atoms=atoms,
    )


def _progress_bar(steps: int, progress: bool | None):
    import sys

    if progress is False or (progress is None and not sys.stderr.isatty()):
        return None
    from tqdm.auto import tqdm

    return tqdm(total=steps, unit="step", desc="relax", leave=False)


def _tick(bar, opt, target) -> None:
    if opt.nsteps == 0:
        return
    bar.update(1)
    if opt.nsteps % 20 == 0:
        f = target.get_forces()
        bar.set_postfix(E=f"{target.get_potential_energy():.6g}",
                        fmax=f"{np.sqrt((f**2).sum(axis=1)).max():.2e}")
