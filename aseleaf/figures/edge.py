"""Fig. `edge`: height of the edge l^y(θ) against its length l^x(θ), Eq. `r`, for several √g0.

R is chosen for each √g0 so that the wavelength λ is the same (Sec. VIII), and
each curve is drawn over three waves, stacked one above the other with equal
aspect so the shapes are true. Above √g0 ≈ 5.6033 (:func:`aseleaf.analytic.
self_contact_sqrt_g0`) the centre line touches itself at the middle of the wave.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import analytic, plots

SQRT_G0 = (1.2, 4 / 3, 2.0, 3.0, 4.0, 5.6)
LABEL = "edge"


def curves(sqrt_g0s=SQRT_G0, lam: float = 1.0, n: int = 2000,
           periods: float = 3.0) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(√g0, l^x, l^y) of :func:`aseleaf.analytic.edge_curve` for each √g0 (Eq. `r`).

    Parameters
    ----------
    sqrt_g0s : sequence of float, default :data:`SQRT_G0`
        The edge stretches √g0 (> 1).
    lam : float, default 1.0
        The wavelength λ all curves share (R is chosen for each √g0).
    n : int, default 2000
        Points per curve.
    periods : float, default 3.0
        Waves drawn.

    Returns
    -------
    list of tuple
        (√g0, lx_n, ly_n) for each √g0: float and two arrays (n,), lengths in
        the units of ``lam``.

    Examples
    --------
    >>> [(g, lx.shape) for g, lx, ly in curves((2.0,), n=50)]
    [(2.0, (50,))]
    """
    return [(g, *analytic.edge_curve(g, lam=lam, n=n, periods=periods)) for g in sqrt_g0s]


def make(out: Path, quick: bool = False) -> dict[str, Any]:
    """Draw Fig. `edge` into ``out`` (edge.png, edge.pdf); ``quick`` uses fewer points.

    Parameters
    ----------
    out : pathlib.Path or str
        The folder to write into (it must exist).
    quick : bool, default False
        600 points a curve instead of 3,000.

    Returns
    -------
    dict
        ``figure``, ``wavelength``, ``periods``, ``curves`` (per √g0: R of
        Eq. `wavelength`, the range of l^y and the end of l^x),
        ``self_contact_sqrt_g0`` and ``files``.
    """
    out = Path(out)
    lam = 1.0
    data = curves(lam=lam, n=600 if quick else 3000)
    fig = plots.new_figure(figsize=(7.0, 8.0))
    ax = fig.add_subplot()
    offset, gap = 0.0, 0.25 * lam
    rows = []
    for k, (g, lx_n, ly_n) in enumerate(data):
        lo, hi = float(ly_n.min()), float(ly_n.max())
        shift = offset - hi
        ax.plot(lx_n, ly_n + shift, color=f"C{k}", lw=1.4)
        ax.text(-0.08 * lam, shift + 0.5 * (lo + hi), rf"$\sqrt{{g_0}}={g:.4g}$", ha="right",
                va="center", fontsize=9, color=f"C{k}")
        offset = shift + lo - gap
        rows.append({"sqrt_g0": g, "R": analytic.radius_for_wavelength(g, lam),
                     "ly_min": lo, "ly_max": hi, "lx_end": float(lx_n[-1])})
    ax.set_aspect("equal")
    ax.set_xlim(-0.9 * lam, 3.05 * lam)
    ax.set_yticks([])
    ax.set_xlabel(r"$l^x(\theta)/\lambda$")
    ax.set_ylabel(r"$l^y(\theta)$ (curves offset)")
    ax.set_title(r"Fig. edge: $l^y$ against $l^x$ of Eq. r, fixed $\lambda$")
    for spine in ("left", "right", "top"):
        ax.spines[spine].set_visible(False)
    files = [plots.save(fig, out / f"{LABEL}.{ext}") for ext in ("png", "pdf")]
    return {"figure": LABEL, "wavelength": lam, "periods": 3.0, "curves": rows,
            "self_contact_sqrt_g0": analytic.self_contact_sqrt_g0(),
            "files": [str(f) for f in files]}
