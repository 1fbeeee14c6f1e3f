"""The self-contact term E_c of one sheet: its material data, Verlet lists and evaluation.

:class:`Contact` evaluates E_c = s𝒦/(2a) Σ_{(i,j) far} [min(0, ``|u_ij|²`` − r_c²)]²
(:mod:`aseleaf.contact`) over a Verlet list in two levels. The *searched*
list holds the far pairs closer than r_c + skin (:func:`aseleaf.contact.far_pairs`);
it is rebuilt only when an atom has moved more than skin/2 since it was built,
or the cell has changed, and its material test is made then, once. The
*working* list, which the calls evaluate, holds the pairs of the searched one
closer than r_c + skin/4 (:data:`INNER`): refiltered by one pass over the
searched list when an atom has moved more than skin/8 since, it is 2–3×
shorter (the pairs within r_c + skin grow with the distance, the sheets lying
in stacks), so a call costs a pass over the positions and one over the short
list.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..lattice import SheetSpec, material_positions
from ..metric import Metric, from_dict
from .options import ContactSpec
from .search import CLOSED, FREE, far_pairs, lattice_blocks

__all__ = ["Contact", "INNER"]

#: the working list's skin as a fraction of the searched list's (this module's docstring)
INNER = 0.25


class Contact:
    """The contact term of one sheet: material data, its Verlet list and its evaluation.

    ``evaluate`` adds the term to forces, per-atom energies and the virial and
    returns its energy; the list is rebuilt when needed (``rebuilds`` counts).

    Parameters
    ----------
    spec : aseleaf.lattice.SheetSpec
        The sheet (its nx, ny, layers, spacing a, periodicity).
    metric : aseleaf.metric.Metric or dict
        The imposed metric g, whose rest distances decide which pairs are far.
    params : dict
        The contact parameters radius, stiffness, exclusion, skin (lengths in
        the sheet's units), as :func:`aseleaf.contact.resolve` gives them.
    K : float, default 1.0
        The modulus 𝒦; the term's prefactor is stiffness·𝒦/(2a).

    Examples
    --------
    >>> import aseleaf
    >>> from aseleaf.contact import resolve
    >>> from aseleaf.lattice import SheetSpec
    >>> p = aseleaf.strip(12, 4, "1").calc.parameters
    >>> term = Contact(SheetSpec(**p["sheet"]), p["metric"], resolve(True))
    >>> term.g_i3.shape, term.scale
    ((96, 3), 0.5)
    """

    def __init__(self, spec: SheetSpec, metric: Metric | dict, params: dict[str, float],
                 K: float = 1.0):
        self.spec, self.params = spec, ContactSpec(**params)
        X_i3, _ = material_positions(spec)
        L = spec.material_length
        x = X_i3[:, 0] % L if spec.periodic else X_i3[:, 0]
        g = from_dict(metric).tensor(x, X_i3[:, 1])
        self.material_i3 = X_i3
        self.g_i3 = np.ascontiguousarray(np.stack([np.broadcast_to(c, x.shape) for c in g], 1),
                                         dtype=np.float64)
        self.scale = self.params.stiffness * K / (2 * spec.a)  # E_c = scale Σ (r² − r_c²)²
        self.mode = FREE if not spec.periodic else CLOSED
        self.rebuilds = self.refilters = 0
        self._blocks: dict[tuple[float, float], tuple[np.ndarray, ...]] = {}
        self._ref: np.ndarray | None = None  # positions at the search, and at the refilter
        self._ref_in = np.empty((0, 3))
        self._limit_in = 0.0  # how far atoms may move from _ref_in with both lists valid
        self._ref_cell = np.zeros(3)
        self._searched = (np.empty(0, dtype=np.int64),) * 3
        self.i_p = self.j_p = self.n_p = np.empty(0, dtype=np.int64)

    def blocks(self, cutoff: float, exclusion: float) -> tuple[np.ndarray, ...]:
        """Lattice blocks for a search to ``cutoff`` past ``exclusion``: (order, start, rest,
        X_t, g_t).

        A block is a run of columns of one row, all layers; block b holds atoms
        order[start[b]:start[b + 1]] (slots t, in which X_t and g_t hold their
        material positions and metrics), and rest[b] = (x, y, z ranges of their
        material positions, max g_xx, ``|g_xy|``, g_yy). Its run is as long as keeps
        its rest diameter below (exclusion − cutoff)/2: two such blocks within
        cutoff of each other in a sheet near rest are then nearer than the
        exclusion and skipped without looking at their atoms.
        """
        key = (float(cutoff), float(exclusion))
        if key not in self._blocks:
            self._blocks[key] = lattice_blocks(self.spec, self.material_i3, self.g_i3,
                                                0.5 * (exclusion - cutoff))
        return self._blocks[key]

    def pairs(self, pos_i3: np.ndarray, cellx_3: np.ndarray):
        """(i_p, j_p, n_p): the working list, the far pairs within r_c + INNER·skin.

        Valid while no atom has moved more than ``_limit_in`` since it was
        filtered; past that it is refiltered from the searched list, or, if an
        atom has moved more than skin/2 since the search, both are rebuilt.
        """
        p = self.params
        if (self._ref is None or pos_i3.shape != self._ref.shape
                or not np.array_equal(cellx_3, self._ref_cell)):
            self._search(pos_i3, cellx_3)
        elif _moved(pos_i3, self._ref_in, self._limit_in**2):
            if _moved(pos_i3, self._ref, (0.5 * p.skin) ** 2):
                self._search(pos_i3, cellx_3)
            else:
                self._refilter(pos_i3, cellx_3)
        return self.i_p, self.j_p, self.n_p

    def _search(self, pos_i3: np.ndarray, cellx_3: np.ndarray) -> None:
        """The searched list (:func:`far_pairs` to r_c + skin), then the working one."""
        p = self.params
        self._searched = far_pairs(self, pos_i3, cellx_3, p.radius + p.skin, p.exclusion)
        self._ref = pos_i3.copy()
        self._ref_cell = np.array(cellx_3, dtype=np.float64)
        self.rebuilds += 1
        self._refilter(pos_i3, cellx_3)

    def _refilter(self, pos_i3: np.ndarray, cellx_3: np.ndarray) -> None:
        """The working list: the searched pairs now within r_c + INNER·skin.

        A pair left out is ≥ r_c + INNER·skin apart, so it stays beyond r_c while
        no atom moves more than INNER·skin/2; and the searched list stays valid
        while none moves more than skin/2 from where it was searched, at most
        ``drift`` of which it had moved by now.
        """
        p = self.params
        inner = INNER * p.skin
        i_o, j_o, n_o = self._searched
        self.i_p, self.j_p, self.n_p = _within(pos_i3, cellx_3, i_o, j_o, n_o,
                                               (p.radius + inner) ** 2)
        drift = math.sqrt(_max_moved2(pos_i3, self._ref))
        self._ref_in = pos_i3.copy()
        self._limit_in = max(min(0.5 * inner, 0.5 * p.skin - drift), 0.0)
        self.refilters += 1

    def evaluate(self, pos_i3: np.ndarray, cellx_3: np.ndarray, forces_i3: np.ndarray,
                 energies_i: np.ndarray, virial_6: np.ndarray) -> float:
        """E_c (one-sided bonds of Eq. `energy2`'s form); −∂E_c/∂x into forces_i3, half of
        each pair's term into energies_i and Σ (∂E_c/∂u) ⊗ u into virial_6 (each skipped
        when empty).

        Parameters
        ----------
        pos_i3 : numpy.ndarray
            float64 positions (N, 3).
        cellx_3 : numpy.ndarray
            float64 (3,): the period ``cell[0]`` (zeros for none).
        forces_i3 : numpy.ndarray
            float64 (N, 3), added to in place.
        energies_i : numpy.ndarray
            float64 (N,) added to in place, or empty (size 0).
        virial_6 : numpy.ndarray
            float64 (6,) added to (xx, yy, zz, yz, xz, xy), or empty.

        Returns
        -------
        float
            E_c, in 𝒦a³.
        """
        i_p, j_p, n_p = self.pairs(pos_i3, cellx_3)
        r = self.params.radius
        if energies_i.size == 0 and virial_6.size == 0:
            return _pair_forces(pos_i3, cellx_3, i_p, j_p, n_p, r * r, self.scale, forces_i3)
        return _pair_terms(pos_i3, cellx_3, i_p, j_p, n_p, r * r, self.scale, forces_i3,
                           energies_i, virial_6)


@njit(fastmath=True, cache=True)
def _max_moved2(pos, ref):  # pragma: no cover - numba
    """The largest squared distance an atom has moved from ref."""
    p, r = pos.reshape(-1), ref.reshape(-1)
    m = 0.0
    for i in range(len(pos)):  # no early exit: LLVM vectorises it
        d0, d1, d2 = p[3 * i] - r[3 * i], p[3 * i + 1] - r[3 * i + 1], p[3 * i + 2] - r[3 * i + 2]
        m = max(m, d0 * d0 + d1 * d1 + d2 * d2)
    return m


@njit(cache=True)
def _moved(pos, ref, limit2):  # pragma: no cover - numba
    """Whether any atom has moved more than √limit2 from ref (or the sizes differ)."""
    return pos.shape != ref.shape or _max_moved2(pos, ref) > limit2


@njit(fastmath=True, cache=True, inline="always")
def _u(pos, cellx, i, j, n):  # pragma: no cover - numba
    """u_ij = x_j + n c − x_i, c = cell[0]."""
    return (pos[j, 0] + n * cellx[0] - pos[i, 0], pos[j, 1] + n * cellx[1] - pos[i, 1],
            pos[j, 2] + n * cellx[2] - pos[i, 2])


@njit(cache=True)
def _within(pos, cellx, i_p, j_p, n_p, cut2):  # pragma: no cover - numba
    """The pairs of (i_p, j_p, n_p) closer than √cut2, in their order."""
    keep = np.empty(len(i_p), dtype=np.int64)
    m = 0
    for p in range(len(i_p)):
        ux, uy, uz = _u(pos, cellx, i_p[p], j_p[p], n_p[p])
        keep[m] = p
        m += ux * ux + uy * uy + uz * uz < cut2  # no branch: the slot is reused if not kept
    keep = keep[:m]
    return i_p[keep], j_p[keep], n_p[keep]


@njit(fastmath=True, cache=True)
def _pair_forces(pos, cellx, i_p, j_p, n_p, rc2, scale, forces):  # pragma: no cover - numba
    """Σ scale (r² − r_c²)² over the pairs with r < r_c, its forces added: the fast path."""
    e = 0.0
    for p in range(len(i_p)):
        i, j = i_p[p], j_p[p]
        ux, uy, uz = _u(pos, cellx, i, j, n_p[p])
        d = min(ux * ux + uy * uy + uz * uz - rc2, 0.0)  # no branch: pairs past r_c add 0
        e += d * d
        g = 4.0 * scale * d  # ∂E/∂u = g u
        forces[i, 0] += g * ux
        forces[i, 1] += g * uy
        forces[i, 2] += g * uz
        forces[j, 0] -= g * ux
        forces[j, 1] -= g * uy
        forces[j, 2] -= g * uz
    return scale * e


@njit(cache=True)
def _pair_terms(pos, cellx, i_p, j_p, n_p, rc2, scale, forces, energies,
                vir):  # pragma: no cover - numba
    """:func:`_pair_forces`, and half of each pair's term into energies, Σ (∂E/∂u) ⊗ u into
    vir (each unless empty)."""
    e = 0.0
    for p in range(len(i_p)):
        i, j = i_p[p], j_p[p]
        ux, uy, uz = _u(pos, cellx, i, j, n_p[p])
        d = ux * ux + uy * uy + uz * uz - rc2
        if d >= 0.0:
            continue
        t = scale * d * d
        e += t
        g = 4.0 * scale * d
        forces[i, 0] += g * ux
        forces[i, 1] += g * uy
        forces[i, 2] += g * uz
        forces[j, 0] -= g * ux
        forces[j, 1] -= g * uy
        forces[j, 2] -= g * uz
        if energies.size > 0:
            energies[i] += 0.5 * t
            energies[j] += 0.5 * t
        if vir.size > 0:
            vir[0] += g * ux * ux
            vir[1] += g * uy * uy
            vir[2] += g * uz * uz
            vir[3] += g * uy * uz
            vir[4] += g * ux * uz
            vir[5] += g * ux * uy
    return e
