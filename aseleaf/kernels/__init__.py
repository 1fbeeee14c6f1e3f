"""Numba kernels for Eq. `energy2`, E = 𝒦/(2a) Σ_b (``|u_b|²`` − r_b²)², on the lattice grid.

* :mod:`aseleaf.kernels.grid` — the grid's index arithmetic: atoms ordered
  (layer, row, column), every bond a fixed offset (:func:`forward`,
  :func:`neighbour`), the flat rest table (:func:`rest_index`), the lattice's
  bonds and material positions filled in, and :func:`unwrap`;
* :mod:`aseleaf.kernels.stencil` — the fast kernel, one fused pass over the
  rows (:func:`stencil_rows`, :func:`stencil_parallel`), and the virial from
  its forces (:func:`virial`);
* :mod:`aseleaf.kernels.nearest_image` — the same energy with the nearest
  image on every bond: the fallback :func:`generic` and the NumPy reference
  :func:`energy_forces_numpy`;
* :mod:`aseleaf.kernels.arrays` — one-pass array helpers (:func:`close`,
  :func:`max_norm2`).

Their names are re-exported here; ``aseleaf._kernels`` still imports, with a
DeprecationWarning, for one release.
"""

from .arrays import close, max_norm2
from .grid import (
    bond_count,
    fill_bonds,
    fill_positions,
    forward,
    forward_grid,
    neighbour,
    rest_index,
    unwrap,
)
from .nearest_image import atom_sums, energy_forces_numpy, generic, nearest_bond
from .stencil import FASTMATH, stencil_parallel, stencil_rows, virial

__all__ = [
    "forward", "bond_count", "rest_index", "fill_bonds", "forward_grid", "fill_positions",
    "neighbour", "unwrap",
    "stencil_rows", "stencil_parallel", "virial", "FASTMATH",
    "nearest_bond", "atom_sums", "generic", "energy_forces_numpy",
    "close", "max_norm2",
]
