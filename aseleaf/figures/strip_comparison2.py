"""Fig. `strip_comparison2`: longer-period Euler–Lagrange solutions at √g0 = L/λ = 4/3.

The paper compares its lowest-energy solution, "energy 1.2075 𝒦a³", with the
θf = π solution of Fig. `strip_comparison`. That number is E·200/L, the
energy per length rescaled to L = 200 (docs/paper_notes.md, "1.2075 is an
energy per length"): on the C1:C2 = 2:3 branch it is reached at θf = 1.1305π.
The branch goes on (see examples/elastica_branch.py) and E·200/L keeps falling
towards the helix limit; this figure draws the θf = π, 1.1305π and a long
solution, all scaled by R = 200/π.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from .. import elastica, plots
from ..continuum import PAPER_R

PAPER_VALUE = 1.2075


def _scaled_energy(sol: elastica.Solution) -> float:
    return sol.energy() * 200.0 / sol.length()


def make(out: Path, quick: bool = False) -> dict:
    """Draw the longer-period Euler–Lagrange solutions at √g0 = 4/3 (Fig. `strip_comparison2`).

    Follows the branch of Eq. `VAR4` from θf = π by arclength continuation,
    finds the θf where E·200/L equals the paper's 1.2075 𝒦a³ (brentq), and
    draws the θf = π, matched and last solutions and E·200/L along the branch
    (strip_comparison2.png, .pdf).

    Parameters
    ----------
    out : pathlib.Path
        The folder to write into (it must exist).
    quick : bool, default False
        The branch to θf = 1.6π (else 4π).

    Returns
    -------
    dict
        ``files``, ``theta_f_of_paper_value`` (and over π), the matched
        solution and its total energy, and the ``branch`` (θf/π, E, E·200/L).
    """
    sqrt_g0 = 4 / 3
    branch = list(elastica.continuation(sqrt_g0, (1.6 if quick else 4.0) * math.pi,
                                        method="arclength"))
    theta_n = np.array([s.theta_f for s in branch])
    e_n = np.array([_scaled_energy(s) for s in branch])
    k = int(np.flatnonzero(e_n < PAPER_VALUE)[0])
    theta_match = brentq(lambda th: _scaled_energy(elastica.shoot(sqrt_g0, th, guess=branch[k]))
                         - PAPER_VALUE, theta_n[k - 1], theta_n[k], xtol=1e-10)
    match = elastica.shoot(sqrt_g0, theta_match, guess=branch[k])
    shown = {"θf = π (Fig. strip_comparison)": branch[0],
             f"θf = {theta_match / math.pi:.4f}π (E·200/L = {PAPER_VALUE})": match,
             f"θf = {branch[-1].theta_f / math.pi:.2f}π": branch[-1]}

    fig = plots.new_figure(figsize=(10.0, 4.0))
    ax_shape, ax_e = fig.subplots(1, 2)
    for label, sol in shown.items():
        theta = np.linspace(0.0, sol.theta_f, 800)
        l_m3 = sol.frame(theta, PAPER_R)[0]
        ax_shape.plot(l_m3[:, 0], l_m3[:, 1], label=label)
    ax_shape.set_xlabel("$l^x$")
    ax_shape.set_ylabel("$l^y$")
    ax_shape.set_aspect("equal")
    ax_shape.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.02))
    ax_e.plot(theta_n / math.pi, e_n, "-", label="E·200/L on the branch")
    ax_e.axhline(PAPER_VALUE, ls=":", c="k", label="paper: 1.2075")
    ax_e.plot([theta_match / math.pi], [PAPER_VALUE], "o")
    ax_e.set_xlabel("θf / π")
    ax_e.set_ylabel(r"E·200/L  [$\mathcal{K}a^3$]")
    ax_e.legend(fontsize=7)
    files = [plots.save(fig, out / f"strip_comparison2{s}") for s in (".png", ".pdf")]
    return {
        "files": [str(f) for f in files],
        "theta_f_of_paper_value": theta_match,
        "theta_f_of_paper_value_over_pi": theta_match / math.pi,
        "solution_at_paper_value": match.todict(),
        "total_energy_at_paper_value": match.energy(),
        "branch": [{"theta_f_over_pi": s.theta_f / math.pi, "E": s.energy(),
                    "E_200_over_L": _scaled_energy(s)} for s in branch],
    }
