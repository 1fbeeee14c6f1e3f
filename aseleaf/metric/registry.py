"""Metrics by name: the kinds a config or a trajectory names, rebuilt by :func:`from_dict`.

A config's ``[metric]`` table and a trajectory's calculator parameters hold a
metric as ``{"kind": K, ...}`` (:meth:`~aseleaf.metric.Metric.todict`);
:data:`KINDS` maps each K to its class in :mod:`aseleaf.metric.kinds`.
:func:`parse` makes a metric of a bare text √g_xx(x, y).
"""

from __future__ import annotations

import inspect
from typing import Any

from ..errors import MetricError
from .kinds import EdgeStretch, Exponentials, Expression, Inverse, Linear, Metric, Table, Tensor

__all__ = ["KINDS", "parse", "from_dict"]

#: metric kind (``Metric.kind``) -> its class
KINDS: dict[str, type[Metric]] = {
    cls.kind: cls for cls in (Linear, Exponentials, EdgeStretch, Inverse, Table, Expression,
                              Tensor)
}


def parse(text: str) -> Expression:
    r"""The metric √g_xx(x, y) = ``text``, g_xy = 0, g_yy = 1: an :class:`Expression`.

    Parameters
    ----------
    text : str
        An expression of x and y, e.g. ``"1 - y/63.66"`` (Eq. `linear_metric`
        with √g0 = 1 and R = 200/π) or ``"1/(1 + y/2)"`` (Fig. `trumpet` b).

    Returns
    -------
    Expression

    Raises
    ------
    MetricError
        If the text does not parse or uses a name outside
        :data:`~aseleaf.metric.ALLOWED_NAMES`.

    Notes
    -----
    .. math::

        \sqrt{g_{xx}(x, y)} = \texttt{text}(x, y).

    ``aseleaf.strip`` and ``aseleaf.cylinder`` call this for a metric given as
    a string.

    Examples
    --------
    >>> float(parse("1 - y/63.66").sqrt_gxx(0.0, 63.66 / 2))
    0.5
    """
    return Expression(text)


def from_dict(spec: dict[str, Any] | Metric) -> Metric:
    r"""Rebuild a metric from :meth:`Metric.todict` output or a config's ``[metric]`` table.

    Parameters
    ----------
    spec : dict or Metric
        ``{"kind": K, ...}`` with K one of :data:`KINDS` (linear, exponentials,
        edge, inverse, table, expression, tensor) and the keyword arguments of that class
        (``{"kind": "linear", "sqrt_g0": 1.0, "R": 63.66}``);
        ``{"sqrt_gxx": "..."}`` without a kind is an expression;
        ``{"kind": "table", "file": path}`` reads a two-column file. A Metric
        is returned as it is.

    Returns
    -------
    Metric

    Raises
    ------
    MetricError
        If ``spec`` is not a dict, has no kind and no sqrt_gxx, names an
        unknown kind or unknown keys (the message lists the valid ones), or
        the class refuses its values.

    Notes
    -----
    The round trip ``from_dict(m.todict())`` gives a metric with the same
    g_αβ(x, y) everywhere, which is how a trajectory remembers the metric of
    Eq. `energy2`:

    .. math::

        g^{\text{rebuilt}}_{\alpha\beta}(x, y) = g_{\alpha\beta}(x, y).
    """
    if isinstance(spec, Metric):
        return spec
    if not isinstance(spec, dict):
        raise MetricError(f"a metric is given as a table of keys, got {spec!r}")
    spec = dict(spec)
    kind = spec.pop("kind", "expression" if "sqrt_gxx" in spec else None)
    if kind is None:
        raise MetricError("the metric needs either sqrt_gxx = \"expression\" or kind = one of "
                          f"{', '.join(sorted(KINDS))}")
    if not isinstance(kind, str) or kind not in KINDS:
        raise MetricError(f"unknown metric kind {kind!r}; valid kinds are "
                          f"{', '.join(sorted(KINDS))}")
    if kind == "table" and "file" in spec:
        if set(spec) != {"file"}:
            raise MetricError("a table metric takes either file or y and sqrt_gxx, not both")
        return Table.from_file(spec["file"])
    cls = KINDS[kind]
    allowed = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    unknown = sorted(set(spec) - set(allowed))
    if unknown:
        raise MetricError(f"unknown key(s) {', '.join(unknown)} for metric kind {kind!r}; "
                          f"allowed keys are kind, {', '.join(allowed)}")
    try:
        return cls(**spec)
    except TypeError as exc:
        raise MetricError(f"metric kind {kind!r}: {exc}") from None
