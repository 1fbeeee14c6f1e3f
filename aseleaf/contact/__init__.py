"""Self-contact: an excluded-volume term between parts of the sheet far apart at rest.

Eq. `energy2` has no self-avoidance: folds of a relaxed sheet can pass through
each other. This optional term (``strip(..., contact=True)``) adds a one-sided
bond of Eq. `energy2`'s own form between every pair of atoms that are far
apart along the sheet at rest and close in space,

    E_c = s𝒦/(2a) Σ_{(i,j) far} [min(0, |u_ij|² − r_c²)]²,

u_ij = x_j + n c − x_i (n the image across the x period c = cell[0]). Its
value and first derivative vanish at |u| = r_c, so it is C¹ there; like
Eq. `energy2` it is a polynomial in the positions (no square root).

**Far apart at rest.** A pair is *far* when its rest distance
D² = Δ·ḡ·Δ exceeds the exclusion m, with Δ the material vector (the nearest
material image on a cylinder; the image that matches the deformed one on an
x-periodic strip) and ḡ the mean of the metric at the two atoms (g_zz = 1).
Bonded and nearby atoms are never far. The rest distance, not the bare
material distance, is what matters: on the far side of Fig. `Membrane_setup`
√g_xx = 0.08, so atoms 12 a apart in the material are 1 a apart at rest.

**Defaults** (for lattice spacing a; two layers are t = a√(2/3) ≈ 0.82 a thick):

* ``radius`` r_c = a, the nearest-neighbour distance: distant parts come no
  closer than neighbouring atoms of the lattice, so two sheets pressed
  together stack as the layers do (a layer spacing a√(2/3) between their
  outer layers, mid-surfaces 2t apart for two layers). It exceeds a/√3, the
  distance from a lattice triangle's centre to its corners, so every point of
  a layer is within r_c of one of its atoms: no atom passes through a layer
  unrepelled. :func:`overlaps` counts the atoms closer than 0.5 a, half of
  r_c, to an atom far from them at rest.
* ``stiffness`` s = 1: a pair pressed to just inside r_c = a is as stiff as a
  lattice bond (4𝒦a, E'' of Eq. `energy2` at rest), so contact forces are
  of the sheet's own size and the optimizers' step sizes still suit it.
* ``exclusion`` m = 4a (the rest distance of :func:`overlaps`): beyond the
  bonds (a), second neighbours (√3 a, 2a) and the pairs across the layers
  (up to 2.2 a), and large enough that a bend brings no pair within r_c
  unless the sheet folds back on itself: an arc of rest length 4a has a
  chord ≥ a down to a bending radius of 0.81 a, the sheet's thickness.
* ``skin`` 0.5 a of the Verlet list (below).

**Neighbour search.** A Verlet list in two levels (:mod:`aseleaf.contact.term`)
over the far pairs found in O(N) by blocks of the lattice in a hashed cell
list (:mod:`aseleaf.contact.search`).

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
