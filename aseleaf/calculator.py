"""LeafCalculator: Eq. `energy2` as an ASE calculator.

    E = 𝒦/(2a) Σ_⟨ij⟩ [u_ij² − Δ_ij·g·Δ_ij]²

summed once over nearest-neighbour pairs of the sheet, with the metric g
carried in the rest lengths Δ·g·Δ (see :mod:`aseleaf.lattice`). Energies are
in units of 𝒦a³ when positions are in units of a. With ``contact`` the
self-contact term of :mod:`aseleaf.contact` is added; without it the
calculator is exactly Eq. `energy2`.
"""

from __future__ import annotations

import os
from functools import cached_property
from typing import Any

import numpy as np
from ase import Atoms
from ase.calculators.calculator import Calculator, PropertyNotImplementedError, all_changes

from . import kernels as _kernels
from .contact.options import resolve as _resolve_contact
from .contact.term import Contact
from .errors import InputError
from .lattice import Lattice, SheetSpec, build_lattice
from .metric import from_dict
from .threads import limit_blas

__all__ = ["LeafCalculator", "fmax"]

#: threads of the stencil kernel (ASELEAF_THREADS); 1 = serial, which wins on a loaded
#: machine (benchmarks/bench_kernel.py measures both)
THREADS = int(os.environ.get("ASELEAF_THREADS", "1"))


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
    contact : None, bool or dict
        The optional self-contact term of :mod:`aseleaf.contact`: None or
        False (the default) leaves it out entirely; True takes its defaults
        (radius a, stiffness 1, exclusion 4a, skin 0.5a); a dict sets some of
        ``radius``, ``stiffness``, ``exclusion``, ``skin``. Stored resolved.

    Raises
    ------
    InputError
        Without sheet or metric, for K ≤ 0, for a metric that is not
        positive definite on the sheet, for bad contact parameters, or for
        Atoms of another size.

    Notes
    -----
    The first LeafCalculator of a process holds BLAS to one thread (``ASELEAF_BLAS_THREADS``,
    :mod:`aseleaf.threads`): ASE's FIRE and LBFGS ran 4.6–50× faster for it on the 4,800-atom
    strip, depending on the load (``benchmarks/test_bench_ase_threads.py``).
    The bonds are rebuilt from ``sheet`` and ``metric``, so :meth:`todict`
    is all a trajectory needs to rebuild the calculator (:func:`aseleaf.load`).
    Only the xx component of the stress is physical for an x-periodic strip,
    which is what ``FrechetCellFilter(atoms, mask=[1, 0, 0, 0, 0, 0])`` relaxes.
    """

    implemented_properties = ["energy", "free_energy", "forces", "stress", "energies"]
    default_parameters: dict[str, Any] = {"K": 1.0, "sheet": None, "metric": None,
                                          "contact": None}
    nolabel = True

    def __init__(self, sheet: dict | SheetSpec | None = None, metric=None, K: float = 1.0,
                 contact: bool | dict | None = None, **kwargs):
        if sheet is None or metric is None:
            raise InputError("LeafCalculator needs sheet= (nx, ny, layers, ...) and metric=")
        if isinstance(sheet, SheetSpec):
            sheet = sheet.todict()
        if not (isinstance(K, int | float) and K > 0):
            raise InputError(f"K must be a positive number, got {K!r}")
        contact = _resolve_contact(contact, float(dict(sheet).get("a", 1.0)))
        limit_blas()  # ASE's optimizers at full speed on this sheet (aseleaf.threads)
        super().__init__(sheet=dict(sheet), metric=from_dict(metric).todict(), K=float(K),
                         contact=contact, **kwargs)

    def set(self, **kwargs):
        if "contact" in kwargs:
            sheet = kwargs.get("sheet", self.parameters.get("sheet")) or {}
            kwargs["contact"] = _resolve_contact(kwargs["contact"], float(sheet.get("a", 1.0)))
        changed = super().set(**kwargs)
        if changed and {"sheet", "metric"} & set(changed):
            for name in ("lattice", "_scratch"):
                self.__dict__.pop(name, None)
        if changed and {"sheet", "metric", "K", "contact"} & set(changed):
            self.__dict__.pop("contact_term", None)
            self.reset()  # the energy changed with them
        return changed

    def todict(self) -> dict[str, Any]:
        p = self.parameters
        c = p.get("contact")
        return {"sheet": dict(p["sheet"]), "metric": dict(p["metric"]), "K": p["K"],
                "contact": None if c is None else dict(c)}

    @cached_property
    def contact_term(self) -> Contact | None:
        """The self-contact term (:mod:`aseleaf.contact`) and its Verlet list, or None."""
        c = self.parameters.get("contact")
        if c is None:
            return None
        return Contact(self.lattice.spec, self.parameters["metric"], c, self.parameters["K"])

    @cached_property
    def lattice(self) -> Lattice:
        """Material positions and rest lengths (built once); bonds by index arithmetic."""
        spec = SheetSpec(**self.parameters["sheet"])
        return build_lattice(spec, from_dict(self.parameters["metric"]))

    @cached_property
    def _scratch(self) -> dict[str, np.ndarray]:
        """Buffers reused on every call: forces (N, 3) and per-thread rows (O(nx·layers))."""
        s, nt = self.lattice.spec, max(1, THREADS)
        n = s.layers * s.ny * s.nx
        return {"forces": np.empty((n, 3)), "energies": np.empty(0),
                "buf": np.empty((nt, 3, 3 * s.layers * (s.nx + 2))),
                "out": np.zeros((nt, 3))}

    def check_state(self, atoms, tol=1e-15):
        """What changed since the last calculation: ASE's ``compare_atoms``, made cheap.

        The same test, property by property in ``all_changes`` (an array only on
        one side is a change; arrays are equal or within tol elementwise), but
        ``np.allclose`` only when ``np.array_equal`` fails, and on the (N, 3)
        positions a compiled loop that stops at the first atom that moved:
        ASE's own check cost more than the kernel each step.
        """
        if self.atoms is None:
            return all_changes[:]
        old, ignored, changes = self.atoms, set(self.ignored_changes), []
        for name in all_changes:
            if name in ignored:
                continue
            if name in ("cell", "pbc"):
                a, b = np.asarray(getattr(old, name)), np.asarray(getattr(atoms, name))
            elif (name in old.arrays) != (name in atoms.arrays):
                changes.append(name)
                continue
            elif name not in old.arrays:
                continue
            else:
                a, b = old.arrays[name], atoms.arrays[name]
            if not _same(a, b, tol):
                changes.append(name)
        return changes

    def max_stretch(self) -> float:
        """Largest |u_b|/r_b over bonds at the last calculation (1 for a sheet at rest)."""
        s2 = getattr(self, "_stretch2", None)
        return 1.0 if s2 is None else float(np.sqrt(s2))

    def calculate(self, atoms=None, properties=("energy",), system_changes=all_changes):
        if atoms is not None:  # what check_state compares, not a full copy (ASE's default)
            self.atoms = _state_copy(atoms, getattr(self, "_state", None))
            self._state = self.atoms
        lat = self.lattice
        n = lat.spec.layers * lat.spec.ny * lat.spec.nx
        if len(self.atoms) != n:
            raise InputError(f"the calculator's sheet has {n} atoms but the Atoms object has "
                             f"{len(self.atoms)}")
        pos_i3 = np.ascontiguousarray(self.atoms.positions, dtype=np.float64)
        cellx_3 = (np.array(self.atoms.cell[0], dtype=np.float64) if self.atoms.pbc[0]
                   else np.zeros(3))
        K, a = self.parameters["K"], self.parameters["sheet"].get("a", 1.0)
        volume = abs(self.atoms.cell.volume)
        self._want_stress = getattr(self, "_want_stress", False) or "stress" in properties
        if "stress" in properties and not volume > 0:
            raise PropertyNotImplementedError("stress needs a cell with non-zero volume")
        want_v = self._want_stress and volume > 0
        sum_d2, virial_6 = self._evaluate(pos_i3, cellx_3, 2 * K / a, K / (4 * a),
                                          "energies" in properties, want_v)
        energy = K / (2 * a) * sum_d2
        if self.contact_term is not None:  # absent: not a single operation more (bit-identical)
            energy += self._add_contact(pos_i3, cellx_3, "energies" in properties, virial_6)
        self.results["energy"] = energy
        self.results["free_energy"] = energy
        self.results["forces"] = self._scratch["forces"]
        if "energies" in properties:
            self.results["energies"] = self._scratch["energies"]
        if want_v:
            self.results["stress"] = virial_6 / volume

    def _add_contact(self, pos_i3, cellx_3, want_e, virial_6) -> float:
        """The contact energy E_c; its forces, per-atom energies and virial added in place."""
        sc = self._scratch
        return self.contact_term.evaluate(pos_i3, cellx_3, sc["forces"],
                                          sc["energies"] if want_e else _EMPTY,
                                          _EMPTY if virial_6 is None else virial_6)

    def _evaluate(self, pos_i3, cellx_3, scale, escale, want_e, want_v):
        """(Σ_b d², Σ_b g_b ⊗ u_b (g_b = scale·d_b u_b) or None), forces (×scale) in the scratch.

        The stencil takes no nearest image, so it is used only while every bond
        is shorter than half the period (max |u|² < λ²/4, which it measures);
        otherwise the positions are unwrapped (e.g. after ``atoms.wrap()``) and,
        if that is not enough, every bond takes its nearest image (slow). So do
        per-atom energies (×escale), asked for rarely.
        """
        lat, sc = self.lattice, self._scratch
        s = lat.spec
        quarter = 0.25 * float(cellx_3 @ cellx_3)
        if not want_e:
            for pos in (pos_i3, None):
                if pos is None:  # wrapped: unwrap once, O(N)
                    pos = np.empty_like(pos_i3)
                    _kernels.unwrap(pos_i3, cellx_3, s.nx, s.ny, s.layers, pos)
                sum_d2, s2, u2 = self._stencil(pos, cellx_3, scale)
                if not (quarter > 0 and u2 >= quarter):
                    self._stretch2 = s2
                    vir = None
                    if want_v:
                        vir = np.empty(6)
                        _kernels.virial(pos, sc["forces"], cellx_3, s.nx, s.ny, s.layers,
                                        s.periodic, lat.rest, lat.width, scale, vir)
                    return sum_d2, vir
        if want_e and len(sc["energies"]) != len(pos_i3):
            sc["energies"] = np.empty(len(pos_i3))
        vir = np.zeros(6 if want_v else 0)
        sum_d2, self._stretch2 = _kernels.generic(
            pos_i3, cellx_3, s.nx, s.ny, s.layers, s.periodic, lat.rest, lat.width, scale,
            escale, sc["forces"], sc["energies"] if want_e else _EMPTY, vir)
        return sum_d2, (0.5 * scale * vir if want_v else None)

    def _stencil(self, pos_i3, cellx_3, scale):
        """One pass of the stencil, forces into the scratch: (Σ_b d², max |u|²/r², max |u|²)."""
        s, sc = self.lattice.spec, self._scratch
        out = sc["out"]
        out[:] = 0.0
        args = (pos_i3, cellx_3, s.nx, s.ny, s.layers, s.periodic, self.lattice.rest,
                self.lattice.width, scale, sc["forces"])
        if len(out) == 1:
            _kernels.stencil_rows(*args, sc["buf"][0], 0, s.ny, out[0])
        else:
            _kernels.stencil_parallel(*args, sc["buf"], out)
        return 0.5 * out[:, 0].sum(), float(out[:, 1].max()), float(out[:, 2].max())


_EMPTY = np.empty(0)


def _same(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """ASE's ``equal(a, b, atol=tol)``: same shape, each element equal or within tol."""
    if a.shape != b.shape:
        return False
    if a.dtype == b.dtype == np.float64 and a.flags.c_contiguous and b.flags.c_contiguous:
        return bool(_kernels.close(a.reshape(-1), b.reshape(-1), tol))  # one pass, no temporary
    if np.array_equal(a, b):
        return True
    return bool(np.allclose(a, b, rtol=0, atol=tol))


def _state_copy(atoms: Atoms, into: Atoms | None = None) -> Atoms:
    """What ASE's ``check_state`` compares (positions, numbers, cell, pbc, initial moments).

    Copied into ``into`` (no allocation) when it has as many atoms, else anew.
    """
    if into is None or len(into) != len(atoms):
        into = Atoms(numbers=atoms.numbers, positions=atoms.positions, cell=atoms.cell,
                     pbc=atoms.pbc)
    else:
        np.copyto(into.arrays["positions"], atoms.arrays["positions"])
        np.copyto(into.arrays["numbers"], atoms.arrays["numbers"])
        into.cell = atoms.cell.array.copy()
        into.pbc = atoms.pbc.copy()
    for name in ("initial_magmoms", "initial_charges"):
        if name in atoms.arrays:
            into.set_array(name, atoms.arrays[name])
        elif name in into.arrays:
            del into.arrays[name]
    return into


def fmax(forces: np.ndarray) -> float:
    """max_i |F_i|: the largest force on any atom (ASE's convergence measure), 0 for none."""
    f = np.ascontiguousarray(forces, dtype=float).reshape(-1)
    if len(f) % 3:
        raise ValueError(f"forces must be (n, 3) or a flat array of 3n values, not {len(f)}")
    return float(np.sqrt(_kernels.max_norm2(f)))
