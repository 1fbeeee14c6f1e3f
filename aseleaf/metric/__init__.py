"""Metrics g_αβ(x, y) imposed on a sheet (Eq. `energy2`).

A metric tells how long a material bond Δ should be: its rest length² is
Δ·g·Δ, with g the 2×2 in-plane tensor (g_xx, g_xy, g_yy) and g_zz = 1 through
the thickness. The sheet builders evaluate the metric once per bond, at the
bond's midpoint in material coordinates (x, y), so rest lengths carry it.

Most of the paper's metrics are diagonal with g_yy = 1 and √g_xx(y) only
(:class:`Linear`, :class:`Exponentials`, :class:`EdgeStretch`,
:class:`Inverse`, :class:`Table`; :mod:`aseleaf.metric.kinds` lists them
with their equations and figures); :class:`Expression` takes any √g_xx(x, y)
as text and :class:`Tensor` g_xx, g_xy, g_yy. Every metric round-trips
through :meth:`Metric.todict` / :func:`from_dict`, which is how a trajectory
remembers it.

The subpackage's modules, whose names are all re-exported here:

* :mod:`aseleaf.metric.expression` — the safe expression language: text
  compiled by a whitelisted AST walk, never ``eval`` (:func:`compile_expression`);
* :mod:`aseleaf.metric.kinds` — the metric classes above;
* :mod:`aseleaf.metric.registry` — the kinds by name (:data:`KINDS`),
  :func:`from_dict` and :func:`parse`;
* :mod:`aseleaf.metric.profile` — the √g_xx(y) of a metric of y alone
  (:func:`y_profile`).

:class:`MetricError` is defined in :mod:`aseleaf.errors`. The old module's
private names (``_KINDS``, ``_variables``, ...) still resolve, with a
DeprecationWarning, for one release.
"""

import importlib as _importlib
import warnings as _warnings

from ..errors import MetricError
from .expression import ALLOWED_NAMES, compile_expression
from .kinds import (
    DiagonalMetric,
    EdgeStretch,
    Exponentials,
    Expression,
    Inverse,
    Linear,
    Metric,
    Table,
    Tensor,
)
from .profile import YProfile, y_profile
from .registry import KINDS, from_dict, parse

__all__ = [
    "Metric",
    "DiagonalMetric",
    "Linear",
    "Exponentials",
    "EdgeStretch",
    "Inverse",
    "Table",
    "Expression",
    "Tensor",
    "MetricError",
    "parse",
    "from_dict",
    "YProfile",
    "y_profile",
    "ALLOWED_NAMES",
    "compile_expression",
    "KINDS",
]

#: the old module's private names -> (their module now, their name there)
_MOVED = {"_KINDS": ("registry", "KINDS"), "_variables": ("expression", "variables_of"),
          "_compile_node": ("expression", "_compile_node"),
          "_FUNCTIONS": ("expression", "_FUNCTIONS"), "_CONSTANTS": ("expression", "_CONSTANTS"),
          "_VARIABLES": ("expression", "_VARIABLES"), "_BINARY": ("expression", "_BINARY"),
          "_MAX_CHARS": ("expression", "_MAX_CHARS"), "_MAX_NODES": ("expression", "_MAX_NODES"),
          "Scalar": ("expression", "Scalar"), "_first_bad": ("kinds", "_first_bad"),
          "_positive": ("kinds", "_positive"), "_number": ("kinds", "_number"),
          "_is_constant": ("profile", "_is_constant")}


def __getattr__(name: str):
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module, new = _MOVED[name]
    _warnings.warn(f"aseleaf.metric.{name} moved to aseleaf.metric.{module}.{new}; import it "
                   "from there", DeprecationWarning, stacklevel=2)
    return getattr(_importlib.import_module(f"{__name__}.{module}"), new)
