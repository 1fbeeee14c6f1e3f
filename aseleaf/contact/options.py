"""The contact option: its parameters, their defaults in units of a, and their checks.

``contact = true`` (or ``strip(..., contact=True)``) turns on the term of
:mod:`aseleaf.contact.term` with :data:`DEFAULTS`, the lengths times the
lattice spacing a; a table gives some of :data:`KEYS` and takes the rest from
the defaults (:func:`resolve`).

**Defaults** (for lattice spacing a; two layers are t = a√(2/3) ≈ 0.82 a thick):

* ``radius`` r_c = a, the nearest-neighbour distance: distant parts come no
  closer than neighbouring atoms of the lattice, so two sheets pressed
  together stack as the layers do (a layer spacing a√(2/3) between their
  outer layers, mid-surfaces 2t apart for two layers). It exceeds a/√3, the
  distance from a lattice triangle's centre to its corners, so every point of
  a layer is within r_c of one of its atoms: no atom passes through a layer
  unrepelled. :func:`~aseleaf.contact.overlaps` counts the atoms closer than
  0.5 a, half of r_c, to an atom far from them at rest.
* ``stiffness`` s = 1: a pair pressed to just inside r_c = a is as stiff as a
  lattice bond (4𝒦a, E'' of Eq. `energy2` at rest), so contact forces are
  of the sheet's own size and the optimizers' step sizes still suit it.
* ``exclusion`` m = 4a (the rest distance of :func:`~aseleaf.contact.overlaps`):
  beyond the bonds (a), second neighbours (√3 a, 2a) and the pairs across the
  layers (up to 2.2 a), and large enough that a bend brings no pair within r_c
  unless the sheet folds back on itself: an arc of rest length 4a has a
  chord ≥ a down to a bending radius of 0.81 a, the sheet's thickness.
* ``skin`` 0.5 a of the Verlet list (:mod:`aseleaf.contact.term`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["ContactSpec", "DEFAULTS", "KEYS", "problems", "resolve"]


@dataclass(frozen=True)
class ContactSpec:
    """The contact term's parameters (lengths absolute; the defaults are those of a = 1,
    the one place they are written).

    Attributes
    ----------
    radius : float, default 1.0
        The contact radius r_c: pairs closer than this are repelled.
    stiffness : float, default 1.0
        s, in units of 𝒦: E_c = s𝒦/(2a) Σ [min(0, ``|u|²`` − r_c²)]².
    exclusion : float, default 4.0
        m: only pairs farther apart than this at rest are repelled.
    skin : float, default 0.5
        The Verlet list's skin (≥ 0).
    """

    radius: float = 1.0
    stiffness: float = 1.0
    exclusion: float = 4.0
    skin: float = 0.5

    def todict(self) -> dict[str, float]:
        """The parameters as a dict of :data:`KEYS`."""
        return asdict(self)


#: contact parameters and their defaults in units of the lattice spacing a (stiffness in 𝒦)
DEFAULTS = ContactSpec().todict()
KEYS = tuple(DEFAULTS)


def _defaults(a: float) -> dict[str, float]:
    """:data:`DEFAULTS` for lattice spacing a (the lengths × a)."""
    return {k: v * (1.0 if k == "stiffness" else a) for k, v in DEFAULTS.items()}


def problems(contact: Any, a: float = 1.0) -> list[str]:
    """Every problem with a ``contact`` option (None, a bool or a dict of :data:`KEYS`).

    Lengths must be finite and > 0 (the skin ≥ 0), the stiffness > 0, and the
    radius below the exclusion.

    Parameters
    ----------
    contact : None, bool or dict
        The option as given (a dict takes some of :data:`KEYS`).
    a : float, default 1.0
        The lattice spacing the default lengths are scaled by.

    Returns
    -------
    list of str
        One message per problem; empty when the option is good.

    Examples
    --------
    >>> problems(True)
    []
    >>> problems({"radius": 5.0})
    ['contact.radius = 5 must be below contact.exclusion = 4 (the rest distance ...']
    """
    if contact is None or isinstance(contact, bool):
        return []
    if not isinstance(contact, dict):
        return [f"contact = {contact!r} must be true, false or a table of "
                f"{', '.join(KEYS)}"]
    out = [f"unknown key contact.{k}; valid keys are {', '.join(KEYS)}"
           for k in sorted(set(contact) - set(KEYS), key=str)]
    p = _defaults(a)
    for k in KEYS:
        v = contact.get(k, p[k])
        ok = (not isinstance(v, bool) and isinstance(v, int | float | np.integer | np.floating)
              and math.isfinite(v) and (v >= 0 if k == "skin" else v > 0))
        if not ok:
            unit = "𝒦" if k == "stiffness" else "a"
            out.append(f"contact.{k} = {v!r} must be a finite number "
                       f"{'≥ 0' if k == 'skin' else '> 0'} (default {DEFAULTS[k]:g} {unit})")
        else:
            p[k] = float(v)
    if not out and not p["radius"] < p["exclusion"]:
        out.append(f"contact.radius = {p['radius']:g} must be below contact.exclusion = "
                   f"{p['exclusion']:g} (the rest distance beyond which pairs are repelled), "
                   "or the sheet at rest would repel itself")
    return out


def resolve(contact: Any, a: float = 1.0) -> dict[str, float] | None:
    """The contact parameters with defaults filled in (None for off); InputError if bad.

    ``None`` or ``False``: off. ``True``: :data:`DEFAULTS` (lengths × a). A
    dict: those keys, the rest from the defaults.

    Parameters
    ----------
    contact : None, bool or dict
        The option as given.
    a : float, default 1.0
        The lattice spacing the default lengths are scaled by.

    Returns
    -------
    dict or None
        radius, stiffness, exclusion, skin as floats (lengths absolute), or
        None when contact is off.

    Raises
    ------
    aseleaf.errors.InputError
        If :func:`problems` finds any, all of them in one message.

    Examples
    --------
    >>> resolve(True, a=2.0)
    {'radius': 2.0, 'stiffness': 1.0, 'exclusion': 8.0, 'skin': 1.0}
    >>> resolve({"skin": 0.25}) ["skin"], resolve(False)
    (0.25, None)
    """
    bad = problems(contact, a)
    if bad:
        raise InputError("; ".join(bad))
    if contact is None or contact is False:
        return None
    given = {} if contact is True else contact
    return ContactSpec(**{k: float(given.get(k, v)) for k, v in _defaults(a).items()}).todict()
