"""Self-contact: an excluded-volume term between parts of the sheet far apart at rest.

Eq. `energy2` has no self-avoidance: folds of a relaxed sheet can pass through
each other. This optional term (``strip(..., contact=True)``) adds a one-sided
bond of Eq. `energy2`'s own form between every pair of atoms that are far
apart along the sheet at rest and close in space::

    E_c = s𝒦/(2a) Σ_{(i,j) far} [min(0, |u_ij|² − r_c²)]²,

u_ij = x_j + n c − x_i (n the image across the x period c = cell[0]). Its
value and first derivative vanish at ``|u| = r_c``, so it is C¹ there; like
Eq. `energy2` it is a polynomial in the positions (no square root).

A pair is *far* when its rest distance D = √(Δ·ḡ·Δ) exceeds the exclusion m
(:mod:`aseleaf.contact.search`); the parameters r_c, s, m and the Verlet
skin, and why their defaults are what they are, are told in
:mod:`aseleaf.contact.options`. The pairs are kept in a Verlet list in two
levels (:mod:`aseleaf.contact.term`) over the far pairs found in O(N) by
blocks of the lattice in a hashed cell list (:mod:`aseleaf.contact.search`).

The subpackage's modules, whose public names are all re-exported here:

* :mod:`aseleaf.contact.options` — the ``contact`` option: :class:`ContactSpec`,
  :data:`DEFAULTS`, :func:`problems`, :func:`resolve`;
* :mod:`aseleaf.contact.term` — :class:`Contact`, the term of one sheet: its
  Verlet lists and the pair kernels that evaluate it;
* :mod:`aseleaf.contact.search` — :func:`far_pairs`, the block and cell search;
* :mod:`aseleaf.contact.measures` — :func:`overlaps` and :func:`overlapping`.

The old module's private names (``_u``, ``_lattice_blocks``, ...) still
resolve, with a DeprecationWarning, for one release.
"""

import importlib as _importlib
import warnings as _warnings

from .measures import overlapping, overlaps
from .options import DEFAULTS, KEYS, ContactSpec, problems, resolve
from .search import CELL, CLOSED, FREE, far_pairs
from .term import INNER, Contact

__all__ = ["ContactSpec", "Contact", "resolve", "problems", "overlaps", "far_pairs", "KEYS",
           "INNER", "overlapping", "DEFAULTS", "FREE", "CELL", "CLOSED"]

#: the old module's private names -> (their module now, their name there)
_MOVED = {"_defaults": ("options", "_defaults"), "_lattice_blocks": ("search", "lattice_blocks"),
          **{n: ("search", n) for n in (
              "_frame", "_cells", "_keys", "_slot", "_hash_cells", "_fold", "_gap", "_gap2",
              "_box_rest_bound2", "_rest_bound2", "_far", "_block_pairs", "_atom_pairs",
              "_atom_rest_bound2", "_grow")},
          **{n: ("term", n) for n in (
              "_max_moved2", "_moved", "_u", "_within", "_pair_forces", "_pair_terms")}}


def __getattr__(name: str):
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module, new = _MOVED[name]
    _warnings.warn(f"aseleaf.contact.{name} moved to aseleaf.contact.{module}.{new}; import it "
                   "from there", DeprecationWarning, stacklevel=2)
    return getattr(_importlib.import_module(f"{__name__}.{module}"), new)
