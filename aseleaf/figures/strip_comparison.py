"""Fig. `strip_comparison`: analytic, Euler–Lagrange and direct minimisation of one strip.

(a) the three centre lines (l^y and l^z against l^x); (b) the relaxed lattice
strip in 3-D. The summary holds the three energies side by side.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import plots, starts, strips


def make(out: Path, quick: bool = False) -> dict:
    """Compare the analytic, Euler–Lagrange and relaxed strip (Fig. `strip_comparison`).

    Relaxes the L/λ = 4/3 strip (:func:`aseleaf.strips.compare`), draws (a) the
    three centre lines (Eq. `vectors`, Eq. `VAR4`, the direct minimisation of
    Eq. `energy2`) and (b) the relaxed strip in 3-D, and writes
    strip_comparison.traj, strip_comparison_a/_b .png and .pdf.

    Parameters
    ----------
    out : pathlib.Path
        The folder to write into (it must exist).
    quick : bool, default False
        fmax 1e-2 in at most 2,000 steps (else 1e-4 in 20,000).

    Returns
    -------
    dict
        The energies of :func:`aseleaf.strips.compare` (𝒦a³), ``headline``,
        ``files`` and ``centre_line_max_difference``, the largest gap (units
        of a) between the relaxed and the Euler–Lagrange centre lines.
    """
    traj = out / "strip_comparison.traj"
    res = strips.compare(fmax=1e-2 if quick else 1e-4, steps=2000 if quick else 20_000,
                         trajectory=traj)
    at, sol = res.pop("_atoms"), res.pop("_solution")
    curves = {"direct minimisation": strips.centre_curve(at)}
    start = at.copy()
    start.positions = starts.analytic(at)
    curves["analytic, Eq. vectors"] = strips.centre_curve(start)
    start.positions = strips.el_positions(at, sol)
    curves["Euler–Lagrange, Eq. VAR4"] = strips.centre_curve(start)

    fig = plots.new_figure(figsize=(7.0, 5.0))
    ax_y, ax_z = fig.subplots(2, 1, sharex=True)
    for (label, c), style in zip(curves.items(), ("-", "--", ":"), strict=True):
        ax_y.plot(c[:, 0], c[:, 1] - c[:, 1].mean(), style, label=label)
        ax_z.plot(c[:, 0], c[:, 2] - c[:, 2].mean(), style)
    ax_y.set_ylabel("$l^y$ / a (mean removed)")
    ax_z.set_ylabel("$l^z$ / a (mean removed)")
    ax_z.set_xlabel("$l^x$ / a, l the strip's centre line (mean over y of its cross-section)")
    ax_y.legend(fontsize=8)
    e = res
    note = plots.quick_note(quick, e["direct"]["fmax"], e["direct"]["converged"], target=1e-4)
    res["headline"] = (f"analytic {e['analytic_dominant']:.6f}, Euler–Lagrange "
                       f"{e['euler_lagrange_dominant']:.6f}, direct {e['direct']['energy']:.6f} "
                       "K a^3" + (f" ({note})" if note else ""))
    ax_y.set_title(f"analytic {e['analytic_dominant']:.4f}, Euler–Lagrange "
                   f"{e['euler_lagrange_dominant']:.4f}, direct {e['direct']['energy']:.4f} "
                   r"$\mathcal{K}a^3$" + (f"\n{note}" if note else ""), fontsize=9)
    files = [traj]
    for suffix in (".png", ".pdf"):
        files.append(plots.save(fig, out / f"strip_comparison_a{suffix}"))
        files.append(plots.render_sheet(at, out / f"strip_comparison_b{suffix}", tiles=2,
                                        title="direct minimisation of Eq. energy2"
                                        + (f" ({note})" if note else "")))
    res["files"] = [str(f) for f in files]
    res["centre_line_max_difference"] = float(np.max(np.abs(
        curves["direct minimisation"] - curves["Euler–Lagrange, Eq. VAR4"])))
    return res
