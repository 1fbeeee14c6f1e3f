"""LeafCalculator: Eq. `energy2` as an ASE calculator.

    E = 𝒦/(2a) Σ_⟨ij⟩ [u_ij² − Δ_ij·g·Δ_ij]²

summed once over nearest-neighbour pairs of the sheet, with the metric g
carried in the rest lengths Δ·g·Δ (see :mod:`aseleaf.lattice`). Energies are
in units of 𝒦a³ when positions are in units of a.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np
from ase.calculators.calculator import Calculator, PropertyNotImplementedError, all_changes

from . import _kernels
from .errors import InputError
from .lattice import Lattice, SheetSpec, build_lattice
from .metric import from_dict

__all__ = ["LeafCalculator", "fmax"]


class LeafCalculator(Calculator):
    r"""Energy, forces, stress and per-atom energies of a metric sheet (Eq. `energy2`).

    .. math:: E = \frac{\mathcal{K}}{2a}\sum_b \left(|u_b|^2 - r_b^2\right)^2,
              \qquad u_b = x_j + n_b\,c - x_i,\quad r_b^2 = \Delta_b\cdot g\cdot\Delta_b,

    summed once over the nearest-neighbour bonds b = (i, j) of the lattice,
    n_b the bond's shift across the x period c = cell[0] (zero off a
    periodic cell). Forces are −∂E/∂x_i, per-atom energies split each bond's
    term equally between its atoms, and stress (Voigt, ASE sign) is
    (1/V)∂E/∂ε over the cell volume V.

    Parameters
    ----------
    sheet : dict or SheetSpec
        The :class:`~aseleaf.lattice.SheetSpec` fields (nx, ny, layers,
        geometry, period, origin, a) that fix the lattice and its bonds.
    metric : dict or Metric
        A metric's :meth:`~aseleaf.metric.Metric.todict` (or a Metric).
    K : float
        The modulus 𝒦 (energy per volume); energies are in 𝒦a³.

    Raises
    ------
    InputError
        Without sheet or metric, for K ≤ 0, for a metric that is not
        positive definite on the sheet, or for Atoms of another size.

    Notes
    -----
    The bonds are rebuilt from ``sheet`` and ``metric``, so :meth:`todict`
    is all a trajectory needs to rebuild the calculator (:func:`aseleaf.load`).
    Only the xx component of the stress is physical for an x-periodic strip,
    which is what ``FrechetCellFilter(atoms, mask=[1, 0, 0, 0, 0, 0])`` relaxes.
    """

    implemented_properties = ["energy", "free_energy", "forces", "stress", "energies"]
    default_parameters: dict[str, Any] = {"K": 1.0, "sheet": None, "metric": None}
    nolabel = True

    def __init__(self, sheet: dict | SheetSpec | None = None, metric=None, K: float = 1.0,
                 **kwargs):
        if sheet is None or metric is None:
            raise InputError("LeafCalculator needs sheet= (nx, ny, layers, ...) and metric=")
        if isinstance(sheet, SheetSpec):
            sheet = sheet.todict()
        if not (isinstance(K, int | float) and K > 0):
            raise InputError(f"K must be a positive number, got {K!r}")
        super().__init__(sheet=dict(sheet), metric=from_dict(metric).todict(), K=float(K),
                         **kwargs)

    def set(self, **kwargs):
        changed = super().set(**kwargs)
        if changed and {"sheet", "metric"} & set(changed):
            self.__dict__.pop("lattice", None)
            self.__dict__.pop("_csr", None)
        return changed

    def todict(self) -> dict[str, Any]:
        p = self.parameters
        return {"sheet": dict(p["sheet"]), "metric": dict(p["metric"]), "K": p["K"]}

    @cached_property
    def lattice(self) -> Lattice:
        """Material positions, bonds and rest lengths (built once)."""
        spec = SheetSpec(**self.parameters["sheet"])
        return build_lattice(spec, from_dict(self.parameters["metric"]))

    @cached_property
    def _csr(self):
        lat = self.lattice
        return _kernels.bond_csr(len(lat.material_i3), lat.i_b, lat.j_b, lat.shift_b)

    def max_stretch(self) -> float:
        """Largest |u_b|/r_b over bonds at the last calculation (1 for a sheet at rest)."""
        if getattr(self, "_d_b", None) is None:
            return 1.0
        rest2_b = self.lattice.rest2_b
        return float(np.sqrt(np.max((self._d_b + rest2_b) / rest2_b)))

    def calculate(self, atoms=None, properties=("energy",), system_changes=all_changes):
        super().calculate(atoms, properties, system_changes)
        lat = self.lattice
        n = len(lat.material_i3)
        if len(self.atoms) != n:
            raise InputError(f"the calculator's sheet has {n} atoms but the Atoms object has "
                             f"{len(self.atoms)}")
        pos_i3 = np.ascontiguousarray(self.atoms.positions, dtype=np.float64)
        cellx_3 = (np.array(self.atoms.cell[0], dtype=np.float64) if self.atoms.pbc[0]
                   else np.zeros(3))
        K, a = self.parameters["K"], self.parameters["sheet"].get("a", 1.0)
        if getattr(self, "_d_b", None) is None or len(self._d_b) != lat.n_bonds:
            self._d_b = np.empty(lat.n_bonds)  # per-bond scratch, reused between calls
        d_b = self._d_b
        sum_d2, virial_6 = _kernels.bond_pass(pos_i3, cellx_3, lat.i_b, lat.j_b, lat.shift_b,
                                              lat.rest2_b, d_b)
        forces_i3 = np.empty((n, 3))
        energies_i = np.empty(n)
        _kernels.atom_pass(pos_i3, cellx_3, *self._csr, d_b, forces_i3, energies_i)
        energy = K / (2 * a) * sum_d2
        self.results["energy"] = energy
        self.results["free_energy"] = energy
        self.results["forces"] = forces_i3 * (2 * K / a)
        self.results["energies"] = energies_i * (K / (4 * a))
        volume = abs(self.atoms.cell.volume)
        if volume > 0:
            self.results["stress"] = virial_6 * (2 * K / a) / volume
        elif "stress" in properties:
            raise PropertyNotImplementedError("stress needs a cell with non-zero volume")


def fmax(forces: np.ndarray) -> float:
    """max_i |F_i|: the largest force on any atom (ASE's convergence measure), 0 for none."""
    f = np.asarray(forces, dtype=float)
    return float(np.sqrt(np.einsum("ij,ij->i", f, f)).max()) if len(f) else 0.0
