"""The √g_xx(y) profile of a metric of y alone: what the analytic starts and Eq. `G-B6` need.

:func:`y_profile` gives √g_xx(y) and ∂√g_xx/∂y of any metric with g_xy = 0,
g_yy = 1 and no x in it (every :class:`~aseleaf.metric.DiagonalMetric`, and
expressions and tensors written so), or says why a metric has none.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import MetricError
from .expression import compile_expression, variables_of
from .kinds import DiagonalMetric, Expression, Metric, Tensor
from .registry import from_dict

__all__ = ["YProfile", "y_profile"]


@dataclass(frozen=True)
class YProfile:
    """√g_xx(y) and ∂√g_xx/∂y of a metric that depends on y alone, with g_xy = 0, g_yy = 1.

    Attributes
    ----------
    sqrt_gxx : callable
        y (array, material units of a) → √g_xx(y), an array of y's shape.
    dsqrt_gxx : callable
        y → ∂√g_xx/∂y (per a).
    """

    sqrt_gxx: Callable[[np.ndarray], np.ndarray]
    dsqrt_gxx: Callable[[np.ndarray], np.ndarray]


def y_profile(metric: Metric | dict) -> YProfile:
    """The √g_xx(y) profile of ``metric``, or a :class:`MetricError` saying why it has none.

    Every :class:`DiagonalMetric` has one; an :class:`Expression` has one when
    its text does not use x; a :class:`Tensor` when g_xx does not use x,
    g_xy = 0 and g_yy = 1. Derivatives not known exactly are central
    differences (step 1e-5·max(1, ``|y|``)).

    Parameters
    ----------
    metric : aseleaf.metric.Metric or dict
        A metric, or a table :func:`aseleaf.metric.from_dict` reads.

    Returns
    -------
    YProfile
        The profile's √g_xx(y) and its derivative.

    Raises
    ------
    aseleaf.errors.MetricError
        If the metric depends on x, has g_xy ≠ 0 or g_yy ≠ 1 (or
        :func:`~aseleaf.metric.from_dict` refuses it).

    Examples
    --------
    >>> import numpy as np
    >>> p = y_profile({"sqrt_gxx": "1 + y/10"})
    >>> p.sqrt_gxx(np.array([0.0, 5.0])), p.dsqrt_gxx(np.array([0.0]))
    (array([1. , 1.5]), array([0.1]))
    """
    metric = from_dict(metric)
    if isinstance(metric, DiagonalMetric):
        return YProfile(metric.sqrt_gxx, metric.dsqrt_gxx)
    if isinstance(metric, Expression) and "x" not in metric.variables:
        def s(y):
            y = np.asarray(y, dtype=float)
            return np.broadcast_to(metric.sqrt_gxx(np.zeros_like(y), y), y.shape).astype(float)
    elif (isinstance(metric, Tensor) and "x" not in metric.variables
          and _is_constant(metric, "gxy", 0.0) and _is_constant(metric, "gyy", 1.0)):
        def s(y):
            y = np.asarray(y, dtype=float)
            return np.sqrt(np.broadcast_to(metric.tensor(np.zeros_like(y), y)[0], y.shape))
    else:
        why = ("depends on x" if "x" in getattr(metric, "variables", ())
               else "has g_xy ≠ 0 or g_yy ≠ 1")
        raise MetricError(f"{metric.describe()} {why}; it is not a metric √g_xx(y) of y alone "
                          "with g_xy = 0 and g_yy = 1")

    def ds(y):
        y = np.asarray(y, dtype=float)
        h = 1e-5 * np.maximum(1.0, np.abs(y))
        return (s(y + h) - s(y - h)) / (2 * h)

    return YProfile(s, ds)


def _is_constant(metric: Tensor, key: str, value: float) -> bool:
    text = metric.texts[key]
    return not variables_of(text) and float(compile_expression(text)(np.array(0.0),
                                                                   np.array(0.0))) == value
