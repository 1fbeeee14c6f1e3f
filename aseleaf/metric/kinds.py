"""The metric classes, one per kind: g_αβ(x, y) of Eq. `energy2`'s rest lengths.

:class:`Metric` is the base (a tensor g_xx, g_xy, g_yy of material (x, y) and
its check); :class:`DiagonalMetric` the paper's usual g = diag(g_xx(y), 1).
Each class sets ``kind``, the name :func:`aseleaf.metric.from_dict` knows it
by, and round-trips through ``todict()``: a trajectory remembers its metric so.

Most of the paper's metrics are diagonal with g_yy = 1 and √g_xx(y) only:

* :class:`Linear` — √g0 (1 − y/R), Eq. `linear_metric`;
* :class:`Exponentials` — Σ A_k exp(−y/ℓ_k), Fig. `Membrane_setup`;
* :class:`EdgeStretch` — 1 + (s − 1) exp(−y/ℓ), the edges of examples/edge_scaling;
* :class:`Inverse` — 1/(1 + k y), Fig. `trumpet`;
* :class:`Table` — tabulated (y, √g_xx) with a cubic spline;
* :class:`Expression` — any √g_xx(x, y) written as text, parsed safely.

:class:`Tensor` takes g_xx, g_xy, g_yy as expressions of (x, y).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import MetricError
from .expression import compile_expression, variables_of

__all__ = ["Metric", "DiagonalMetric", "Linear", "Exponentials", "EdgeStretch", "Inverse",
           "Table", "Expression", "Tensor"]


def _first_bad(bad: np.ndarray, x, y) -> tuple[int, float, float]:
    """Flat index and material (x, y) of the first True in ``bad``."""
    k = int(np.flatnonzero(bad.ravel())[0])
    return (k, float(np.broadcast_to(x, bad.shape).ravel()[k]),
            float(np.broadcast_to(y, bad.shape).ravel()[k]))


class Metric:
    r"""A symmetric in-plane metric g(x, y) in material coordinates (base class).

    A metric sets the rest length of every bond of a sheet: the bond with
    material vector Δ = (Δx, Δy, Δz) wants the squared length Δ·g·Δ, the term
    subtracted in Eq. `energy2`. Through the thickness g_zz = 1 and
    g_xz = g_yz = 0. The builders evaluate the metric once per bond, at its
    midpoint (x, y) in material coordinates (docs/conventions.md).

    Subclasses implement :meth:`tensor` and :meth:`todict` and set ``kind``,
    the name :func:`~aseleaf.metric.from_dict` knows them by.

    Attributes
    ----------
    kind : str
        The name :func:`~aseleaf.metric.from_dict` knows the subclass by
        ("linear", "expression", ...); empty for the base class.

    Raises
    ------
    MetricError
        From :meth:`check`, where g is not finite and positive definite.

    Notes
    -----
    Eq. `energy2` with the rest lengths this class supplies:

    .. math::

        E = \frac{\mathcal K}{2a}\sum_{\langle ij\rangle}
            \Big[|\vec u_j - \vec u_i|^2 - \Delta_{ij}\cdot g\cdot\Delta_{ij}\Big]^2,
        \qquad
        \Delta\cdot g\cdot\Delta = g_{xx}\Delta_x^2 + 2g_{xy}\Delta_x\Delta_y
            + g_{yy}\Delta_y^2 + \Delta_z^2 .

    g is the g of Eq. `strain`: a sheet at rest in its metric has ε = 0.
    """

    kind: str = ""

    def tensor(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(g_xx, g_xy, g_yy) at material points (x, y)."""
        raise NotImplementedError

    def todict(self) -> dict[str, Any]:
        """JSON-friendly parameters, ``kind`` included; :func:`~aseleaf.metric.from_dict`
        rebuilds the metric."""
        raise NotImplementedError

    def check(self, x: np.ndarray, y: np.ndarray) -> None:
        """Raise :class:`MetricError` unless g is finite and positive definite at (x, y)."""
        gxx, gxy, gyy = (np.broadcast_to(g, np.broadcast(x, y).shape)
                         for g in self.tensor(x, y))
        with np.errstate(invalid="ignore"):
            bad = ~(np.isfinite(gxx) & np.isfinite(gxy) & np.isfinite(gyy)
                    & (gxx > 0) & (gxx * gyy - gxy**2 > 0))
        if np.any(bad):
            k, xb, yb = _first_bad(bad, x, y)
            vals = (float(gxx.ravel()[k]), float(gxy.ravel()[k]), float(gyy.ravel()[k]))
            raise MetricError(
                f"metric {self.describe()} is not positive definite at material "
                f"row y = {yb:.6g} (x = {xb:.6g}): g_xx, g_xy, g_yy = "
                f"{vals[0]:.6g}, {vals[1]:.6g}, {vals[2]:.6g}; need finite g_xx > 0 and "
                f"g_xx g_yy − g_xy² > 0 everywhere on the sheet")

    def rest_length2(self, x: np.ndarray, y: np.ndarray, delta_b3: np.ndarray) -> np.ndarray:
        """Δ·g·Δ for material bond vectors Δ_b (with g_zz = 1), metric at (x_b, y_b)."""
        gxx, gxy, gyy = self.tensor(x, y)
        dx, dy, dz = delta_b3[:, 0], delta_b3[:, 1], delta_b3[:, 2]
        return gxx * dx**2 + 2.0 * gxy * dx * dy + gyy * dy**2 + dz**2

    def describe(self) -> str:
        """The metric in one line, ``kind(key=value, ...)``, as error messages quote it."""
        args = ", ".join(f"{k}={v!r}" for k, v in self.todict().items() if k != "kind")
        return f"{self.kind}({args})"

    def __repr__(self) -> str:
        return self.describe()


class DiagonalMetric(Metric):
    r"""g = diag(g_xx(y), 1): the paper's usual case, stretched along x by an amount set by y.

    Subclasses implement :meth:`sqrt_gxx` (and, where they know them exactly,
    :meth:`dsqrt_gxx` and :meth:`d2sqrt_gxx`, otherwise taken by central
    differences). Only these metrics give an analytic strip start
    (``relax(initial="analytic")``); they, and expressions of y alone, give
    the bound of Eq. `G-B6`.

    Raises
    ------
    MetricError
        From :meth:`check`, where √g_xx is not finite and positive.

    Notes
    -----
    .. math::

        g = \begin{pmatrix} \sqrt{g_{xx}(y)}^{\,2} & 0 \\ 0 & 1 \end{pmatrix},
        \qquad
        K = -\frac{1}{\sqrt{g_{xx}}}\frac{\partial^2\sqrt{g_{xx}}}{\partial y^2},

    K being the Gaussian curvature of the metric (Sec. II, the equation after
    Eq. `G-B`). A row at material y has rest length √g_xx(y)·L.
    """

    def sqrt_gxx(self, y: np.ndarray) -> np.ndarray:
        """√g_xx at material rows y (an array of y's shape): the row's stretch along x."""
        raise NotImplementedError

    def dsqrt_gxx(self, y: np.ndarray) -> np.ndarray:
        """∂√g_xx/∂y (central differences unless a subclass knows it exactly)."""
        y = np.asarray(y, dtype=float)
        h = 1e-5 * np.maximum(1.0, np.abs(y))
        return (self.sqrt_gxx(y + h) - self.sqrt_gxx(y - h)) / (2 * h)

    def d2sqrt_gxx(self, y: np.ndarray) -> np.ndarray:
        """∂²√g_xx/∂y²."""
        y = np.asarray(y, dtype=float)
        h = 1e-4 * np.maximum(1.0, np.abs(y))
        return (self.sqrt_gxx(y + h) - 2 * self.sqrt_gxx(y) + self.sqrt_gxx(y - h)) / h**2

    def gaussian_curvature(self, y: np.ndarray) -> np.ndarray:
        """K = −(1/√g_xx) ∂²√g_xx/∂y² (Sec. II)."""
        return -self.d2sqrt_gxx(y) / self.sqrt_gxx(y)

    def tensor(self, x, y):
        s = np.asarray(self.sqrt_gxx(np.asarray(y, dtype=float)), dtype=float)
        s = np.broadcast_to(s, np.broadcast(x, y).shape)
        return s**2, np.zeros_like(s), np.ones_like(s)

    def check(self, x, y):
        s = np.broadcast_to(self.sqrt_gxx(np.asarray(y, dtype=float)), np.broadcast(x, y).shape)
        with np.errstate(invalid="ignore"):
            bad = ~(np.isfinite(s) & (s > 0))
        if np.any(bad):
            k, _, yb = _first_bad(bad, x, y)
            raise MetricError(
                f"√g_xx = {float(s.ravel()[k]):.6g} at material row y = {yb:.6g} for metric "
                f"{self.describe()}; √g_xx must be finite and positive everywhere on the sheet")


def _positive(name: str, value: Any) -> float:
    v = _number(name, value)
    if not v > 0:
        raise MetricError(f"{name} must be a positive number, got {value!r}")
    return v


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise MetricError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise MetricError(f"{name} must be finite, got {value!r}")
    return v


class Linear(DiagonalMetric):
    r"""The linear metric of Eq. `linear_metric`, √g_xx = √g0 (1 − y/R), g_yy = 1.

    Parameters
    ----------
    sqrt_g0 : float, optional
        √g_xx on the line y = 0, > 0. The paper's numerical strips use 1 and
        impose the stretch by the period instead (Sec. IX: √g0 = L/λ).
    R : float, optional
        The length over which √g_xx falls to 0, non-zero; default 200/π, the
        strip of Fig. `strip_comparison`. Negative R makes √g_xx grow with y.

    Raises
    ------
    MetricError
        If ``sqrt_g0`` is not a positive number or ``R`` is not a finite,
        non-zero number; when a sheet is built, if it reaches y ≥ R > 0
        (√g_xx ≤ 0 there).

    Notes
    -----
    .. math::

        \sqrt{g_{xx}(y)} = \sqrt{g_0}\,(1 - y/R), \qquad g_{xy} = 0, \quad g_{yy} = 1.

    A strip in this metric, free of constraints, curls into a ring of radius R
    (Sec. V); held at period λ it takes the shapes of Eqs. `vectors` and
    `VAR4`.

    Examples
    --------
    >>> Linear(1.0, 200 / math.pi).sqrt_gxx(np.array([0.0, 100 / math.pi]))
    array([1. , 0.5])
    """

    kind = "linear"

    def __init__(self, sqrt_g0: float = 1.0, R: float = 200 / math.pi):
        self.sqrt_g0 = _positive("sqrt_g0", sqrt_g0)
        self.R = _number("R", R)
        if self.R == 0:
            raise MetricError("R must be non-zero (use a large R for a nearly flat metric)")

    def sqrt_gxx(self, y):
        return self.sqrt_g0 * (1.0 - np.asarray(y, dtype=float) / self.R)

    def dsqrt_gxx(self, y):
        return np.full(np.shape(y), -self.sqrt_g0 / self.R)

    def d2sqrt_gxx(self, y):
        return np.zeros(np.shape(y))

    def todict(self):
        return {"kind": self.kind, "sqrt_g0": self.sqrt_g0, "R": self.R}


class Exponentials(DiagonalMetric):
    r"""A sum of exponentials, √g_xx = offset + Σ_k A_k exp(−y/ℓ_k), g_yy = 1.

    Fig. `Membrane_setup` is ``Exponentials([(0.7, 12), (0.3, 36)])`` with
    ``origin="edge"``: √g_xx falls from 1 at the edge y = 0 towards the offset
    far from it, so the edge is longer than the rows behind it (12.2 times the
    far side of the paper's 60-row sheet); each term gives one generation of
    waves (docs/glossary.md).

    Parameters
    ----------
    terms : list of (float, float)
        The pairs (A_k, ℓ_k): amplitudes (finite numbers) and decay lengths
        (finite, non-zero; negative ℓ grows with y). At least one pair.
    offset : float, optional
        A constant added to the sum, default 0.

    Raises
    ------
    MetricError
        If ``terms`` is not a non-empty list of number pairs, a decay length is
        zero or not finite, or ``offset`` is not a finite number; when a sheet
        is built, if √g_xx ≤ 0 on one of its rows.

    Notes
    -----
    .. math::

        \sqrt{g_{xx}(y)} = c + \sum_k A_k\, e^{-y/\ell_k}, \qquad g_{xy} = 0, \quad g_{yy} = 1.
    """

    kind = "exponentials"

    def __init__(self, terms: list[tuple[float, float]], offset: float = 0.0):
        try:
            pairs = [(float(A), float(ell)) for A, ell in terms]
        except (TypeError, ValueError):
            raise MetricError(f"terms must be a list of (amplitude, length) pairs, "
                              f"got {terms!r}") from None
        if not pairs:
            raise MetricError("exponentials need at least one (amplitude, length) term")
        for A, ell in pairs:
            _number("amplitude", A)
            if not (math.isfinite(ell) and ell != 0):
                raise MetricError(f"decay length must be finite and non-zero, got {ell!r}")
        self.terms = pairs
        self.offset = _number("offset", offset)

    def sqrt_gxx(self, y):
        y = np.asarray(y, dtype=float)
        return self.offset + sum(A * np.exp(-y / ell) for A, ell in self.terms)

    def dsqrt_gxx(self, y):
        y = np.asarray(y, dtype=float)
        return sum(-A / ell * np.exp(-y / ell) for A, ell in self.terms)

    def d2sqrt_gxx(self, y):
        y = np.asarray(y, dtype=float)
        return sum(A / ell**2 * np.exp(-y / ell) for A, ell in self.terms)

    def todict(self):
        return {"kind": self.kind, "terms": [list(t) for t in self.terms], "offset": self.offset}


class EdgeStretch(Exponentials):
    r"""An edge stretched by s, relaxing to rest over ℓ: √g_xx = 1 + (s − 1)e^(−y/ℓ), g_yy = 1.

    The one-term family of edge metrics of ``examples/edge_scaling`` (with
    ``origin="edge"``: the edge at y = 0 is s times its rest length, the far side
    at rest); Eq. `wavelength` gives its edge a wavelength 4πℓ/s.

    Parameters
    ----------
    s : float
        Edge stretch, √g_xx(0); positive.
    ell : float
        Decay length ℓ; positive.

    Raises
    ------
    MetricError
        If ``s`` or ``ell`` is not a positive finite number.
    """

    kind = "edge"

    def __init__(self, s: float, ell: float):
        for name, v in (("s", s), ("ell", ell)):
            if not (isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                    and v > 0):
                raise MetricError(f"{name} must be a positive number, got {v!r}")
        super().__init__([(float(s) - 1.0, float(ell))], offset=1.0)
        self.s, self.ell = float(s), float(ell)

    def todict(self):
        return {"kind": self.kind, "s": self.s, "ell": self.ell}


class Inverse(DiagonalMetric):
    r"""The metric of Fig. `trumpet`, √g_xx = 1/(1 + k y), g_yy = 1.

    Parameters
    ----------
    k : float
        The rate, a finite number. On a cylinder of radius R∞ with its rim at
        y = 0 the bound of Eq. `G-B6` is :math:`R_\infty |k|`: Fig. `trumpet` (a) has
        k = 2π/300 (bound 1) and (b) k = 1/2 (bound 23.87), with R∞ = 300/2π.

    Raises
    ------
    MetricError
        If ``k`` is not a finite number; when a sheet is built, if it reaches
        1 + ky ≤ 0.

    Notes
    -----
    .. math::

        \sqrt{g_{xx}(y)} = \frac{1}{1 + k y}, \qquad
        K = -\frac{2k^2}{(1 + k y)^2}.
    """

    kind = "inverse"

    def __init__(self, k: float):
        self.k = _number("k", k)

    def sqrt_gxx(self, y):
        return 1.0 / (1.0 + self.k * np.asarray(y, dtype=float))

    def dsqrt_gxx(self, y):
        return -self.k / (1.0 + self.k * np.asarray(y, dtype=float)) ** 2

    def d2sqrt_gxx(self, y):
        return 2 * self.k**2 / (1.0 + self.k * np.asarray(y, dtype=float)) ** 3

    def todict(self):
        return {"kind": self.kind, "k": self.k}


class Table(DiagonalMetric):
    r"""Tabulated (y, √g_xx) data, interpolated by a cubic spline; g_yy = 1.

    Parameters
    ----------
    y : sequence of float
        Material y of the rows of the table, strictly increasing, at least 2.
    sqrt_gxx : sequence of float
        √g_xx at those y, as many as ``y``.

    Raises
    ------
    MetricError
        If the columns differ in length, have fewer than 2 rows, hold NaN or
        Inf, or ``y`` is not strictly increasing; when a sheet is built, if
        one of its rows lies outside [y[0], y[-1]] or has √g_xx ≤ 0 there.

    Notes
    -----
    The spline is not-a-knot (natural for 2 or 3 points) and is not
    extrapolated: outside the table √g_xx is NaN, so a sheet wider than the
    table is refused rather than given invented values. ``Table.from_file``
    reads the two columns from a text or CSV file.

    .. math::

        \sqrt{g_{xx}(y)} = S(y), \qquad S(y_k) = s_k, \quad S \in C^2[y_0, y_{n-1}].
    """

    kind = "table"

    def __init__(self, y: list[float], sqrt_gxx: list[float]):
        from scipy.interpolate import CubicSpline

        y_k = np.asarray(y, dtype=float)
        s_k = np.asarray(sqrt_gxx, dtype=float)
        if y_k.ndim != 1 or y_k.shape != s_k.shape or len(y_k) < 2:
            raise MetricError(f"a table needs equal-length 1-D y and sqrt_gxx columns with at "
                              f"least 2 rows, got shapes {y_k.shape} and {s_k.shape}")
        if not (np.all(np.isfinite(y_k)) and np.all(np.isfinite(s_k))):
            raise MetricError("the table holds NaN or Inf")
        if np.any(np.diff(y_k) <= 0):
            raise MetricError("table y values must be strictly increasing")
        self.y_k, self.s_k = y_k, s_k
        self._spline = CubicSpline(y_k, s_k, bc_type="not-a-knot" if len(y_k) > 3 else "natural",
                                   extrapolate=False)

    @classmethod
    def from_file(cls, path: str) -> Table:
        """Read two whitespace- or comma-separated columns y, √g_xx ('#' comments)."""
        try:
            with open(path) as fh:
                text = fh.read().replace(",", " ")
            data = np.loadtxt(text.splitlines(), ndmin=2)
        except OSError as exc:
            raise MetricError(f"cannot read metric table {path!r}: {exc.strerror}") from None
        except ValueError as exc:
            raise MetricError(f"metric table {path!r} is not two numeric columns: {exc}") from None
        if data.shape[1] != 2:
            raise MetricError(f"metric table {path!r} has {data.shape[1]} columns; "
                              "need 2 (y, √g_xx)")
        return cls(data[:, 0], data[:, 1])

    def sqrt_gxx(self, y):
        return self._spline(np.asarray(y, dtype=float))

    def dsqrt_gxx(self, y):
        return self._spline(np.asarray(y, dtype=float), 1)

    def d2sqrt_gxx(self, y):
        return self._spline(np.asarray(y, dtype=float), 2)

    def todict(self):
        return {"kind": self.kind, "y": self.y_k.tolist(), "sqrt_gxx": self.s_k.tolist()}


class Expression(Metric):
    r"""√g_xx(x, y) written as text, with g_xy = 0, g_yy = 1.

    Parameters
    ----------
    sqrt_gxx : str
        An arithmetic expression of the material coordinates x and y, e.g.
        ``"1 - y/63.66"`` or ``"0.7*exp(-y/12) + 0.3*exp(-y/36)"``. It may use
        numbers, ``x``, ``y``, ``pi``, ``e``, ``+ - * / **``, parentheses and the
        functions of :data:`~aseleaf.metric.ALLOWED_NAMES`; see
        :func:`~aseleaf.metric.compile_expression`. It is parsed into a closure
        once, never passed to ``eval``.

    Raises
    ------
    MetricError
        If the text does not parse, uses another name or construct, or is too
        long; when a sheet is built, if √g_xx is not finite and positive on
        one of its atoms or bond midpoints (the message names the row y).

    Notes
    -----
    .. math::

        g = \begin{pmatrix} f(x, y)^2 & 0 \\ 0 & 1 \end{pmatrix},
        \qquad f = \text{the expression}.

    Unlike :class:`DiagonalMetric` an expression may depend on x; the
    Gauss–Bonnet bound (Eq. `G-B6`) accepts it when it does not.
    """

    kind = "expression"

    def __init__(self, sqrt_gxx: str):
        self.text = sqrt_gxx
        self._f = compile_expression(sqrt_gxx)
        self.variables = variables_of(sqrt_gxx)

    def sqrt_gxx(self, x, y):
        return self._f(np.asarray(x, dtype=float), np.asarray(y, dtype=float))

    def tensor(self, x, y):
        with np.errstate(all="ignore"):
            s = self.sqrt_gxx(x, y)
        bad = ~np.isfinite(s) | (s <= 0)
        gxx = np.where(bad, np.nan, s**2)  # a non-positive √g_xx is an error, not its square
        return gxx, np.zeros_like(gxx), np.ones_like(gxx)

    def check(self, x, y):
        with np.errstate(all="ignore"):
            s = np.broadcast_to(self.sqrt_gxx(x, y), np.broadcast(x, y).shape)
        bad = ~(np.isfinite(s) & (s > 0))
        if np.any(bad):
            k, xb, yb = _first_bad(bad, x, y)
            raise MetricError(
                f"√g_xx = {self.text!r} is {float(s.ravel()[k]):.6g} at material row "
                f"y = {yb:.6g} (x = {xb:.6g}); it must be finite and positive everywhere "
                "on the sheet")

    def todict(self):
        return {"kind": self.kind, "sqrt_gxx": self.text}


class Tensor(Metric):
    r"""A general symmetric metric: g_xx, g_xy, g_yy each an expression of (x, y).

    Parameters
    ----------
    gxx, gxy, gyy : str, optional
        Expressions of x and y (the same language as :class:`Expression`) for
        the three components; the defaults "1", "0", "1" are the flat metric.
        These are components of g itself, not square roots.

    Raises
    ------
    MetricError
        If an expression does not parse; when a sheet is built, if g is not
        finite and positive definite at one of its atoms or bond midpoints.

    Notes
    -----
    .. math::

        dr^2 = g_{xx}\,dx^2 + 2g_{xy}\,dx\,dy + g_{yy}\,dy^2,
        \qquad g_{xx} > 0, \quad g_{xx}g_{yy} - g_{xy}^2 > 0,

    the line element of the paper's introduction (Eq. (1)).
    """

    kind = "tensor"

    def __init__(self, gxx: str = "1", gxy: str = "0", gyy: str = "1"):
        self.texts = {"gxx": str(gxx), "gxy": str(gxy), "gyy": str(gyy)}
        self._f = {k: compile_expression(v) for k, v in self.texts.items()}
        self.variables = set().union(*(variables_of(v) for v in self.texts.values()))

    def tensor(self, x, y):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        with np.errstate(all="ignore"):
            return tuple(self._f[k](x, y) for k in ("gxx", "gxy", "gyy"))

    def todict(self):
        return {"kind": self.kind, **self.texts}
