"""Track the √g0 = 4/3 branch of Eq. `VAR4` solutions in θf (Sec. XI) and tabulate energies.

    python examples/elastica_branch.py --out DIR [--quick]

For C1:C2 = 2:3 (Eq. `dominant`) and 1:1 (Eq. `GOOD`) the branch is followed
from the analytic starting point θf = 2π/|α| by

* ``natural-single``: natural-parameter continuation in θf, single shooting;
* ``arclength-single``: pseudo-arclength, single shooting;
* ``arclength-multi``: pseudo-arclength, multiple shooting (segments of π/2);
* ``insert-multi``: from the last arclength-multi solution on, natural steps in
  θf predicted by inserting helix in the middle of each half period (the long
  solutions are helices joined by perversions), multiple shooting.

Writes ``branch.csv`` (one row per solution), ``summary.json``, ``energy.png``
(E and E·200/L against θf), ``shapes.png`` (centre lines), ``profiles.png``
and ``profiles.npz`` (φ̇, ψ̇ and the full state of the longest solutions).  Lengths use
R = 200/π, L = Rθf, λ = L/√g0, energies are Eq. `dominant` in 𝒦a³
(t² = 2/3, w = 11√(3/4)); for 1:1 the same prefactor is applied to E_MIN1.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from aseleaf.continuum import PAPER_R, PAPER_T, PAPER_W, strip_energy_scale  # noqa: E402
from aseleaf.elastica import (  # noqa: E402
    ShootingError,
    Solution,
    analytic_initial_values,
    iter_continuation,
    shoot,
)

SQRT_G0 = 4.0 / 3.0
COLUMNS = [
    "method", "C1", "C2", "theta_f", "theta_f_over_pi", "wavelength", "u4", "phidot0", "px",
    "E_min1", "E", "E_per_length", "E_200_over_L", "sqrt_g0", "H_drift",
    "periodicity_residual", "segments", "psidot_zeros", "min_self_distance",
]


def self_distance(sol: Solution, R: float = PAPER_R, w: float = PAPER_W) -> float:
    """Smallest 3-d distance between points of the strip (width w, centre line and both
    edges) that lie more than R apart in the flat material, over one period and its two
    neighbours; inf if no such pair comes within 2w (no self-contact)."""
    n = max(200, int(4 * R * sol.theta_f / w))
    theta_n = np.linspace(0.0, sol.theta_f, n, endpoint=False)
    l_n3, r2_n3, _ = sol.frame(theta_n, R=R)
    lam = sol.frame(np.array([sol.theta_f]), R=R)[0][0]  # l(θf): one wavelength
    pts, mat = [], []
    for shift in (-1, 0, 1):
        for y in (-w / 2, 0.0, w / 2):
            pts.append(l_n3 + r2_n3 * y + shift * lam)
            mat.append(np.column_stack([R * (theta_n + shift * sol.theta_f), np.full(n, y)]))
    p_i3, m_i2 = np.vstack(pts), np.vstack(mat)
    pairs = cKDTree(p_i3).query_pairs(2 * w, output_type="ndarray")
    if len(pairs) == 0:
        return math.inf
    far = np.linalg.norm(m_i2[pairs[:, 0]] - m_i2[pairs[:, 1]], axis=1) > R
    if not far.any():
        return math.inf
    return float(np.linalg.norm(p_i3[pairs[far, 0]] - p_i3[pairs[far, 1]], axis=1).min())


def row(method: str, sol: Solution) -> dict:
    E = sol.energy()
    L = sol.length()
    return {
        "method": method, "C1": sol.C1, "C2": sol.C2, "theta_f": sol.theta_f,
        "theta_f_over_pi": sol.theta_f / math.pi, "wavelength": sol.wavelength(),
        "u4": sol.u4, "phidot0": sol.phidot0, "px": sol.px, "E_min1": sol.energy_min1(),
        "E": E, "E_per_length": E / L, "E_200_over_L": E * 200.0 / L, "sqrt_g0": sol.sqrt_g0,
        "H_drift": sol.H_drift, "periodicity_residual": sol.max_periodicity_residual,
        "segments": sol.segments, "psidot_zeros": len(sol.psidot_zeros()),
        "min_self_distance": self_distance(sol),
    }


def run_branch(method, C1, C2, theta_stop, budget, out_rows, log, start=None):
    seg = math.inf if method.endswith("single") else math.pi / 2
    kind = method.split("-")[0]
    steps = {"natural": (0.05, 0.5), "arclength": (0.05, 3.0), "insert": (1.0, 20.0)}[kind]
    sols, t0 = [], time.time()
    gen = iter_continuation(SQRT_G0, theta_stop, C1, C2, start=start, method=kind,
                            segment_length=seg, ds=steps[0], ds_max=steps[1])
    for sol in gen:
        sols.append(sol)
        r = row(method, sol)
        out_rows.append(r)
        log(f"[{method} {C1:g}:{C2:g} {time.time() - t0:6.1f}s] θf/π={r['theta_f_over_pi']:8.4f}"
            f"  E={r['E']:.5f}  E·200/L={r['E_200_over_L']:.5f}  u4={sol.u4:.5f}"
            f"  φ̇0={sol.phidot0:.5f}  px={sol.px:.5f}  m={sol.segments}"
            f"  per={r['periodicity_residual']:.1e}  H={r['H_drift']:.1e}"
            f"  contact={r['min_self_distance']:.3g}")
        if time.time() - t0 > budget:
            log(f"[{method}] time budget {budget:.0f}s used")
            break
    return sols


def asymptotics(sols: list[Solution], helix: dict) -> dict:
    """Fit E·200/L = e∞ + c·π/θf on the long solutions (θf > 10π): e∞ against the helix,
    c = energy of the two perversions of one period above the helix."""
    long = [s for s in sols if s.theta_f > 10 * math.pi]
    if len(long) < 3:
        return {}
    x = np.array([math.pi / s.theta_f for s in long])
    y = np.array([s.energy() * math.pi / s.theta_f for s in long])
    c, e_inf = np.polyfit(x, y, 1)
    return {"E_200_over_L_infinity": float(e_inf), "helix": helix["E_200_over_L"],
            "perversion_pair_energy": float(c), "fit_max_error": float(
                np.abs(np.polyval([c, e_inf], x) - y).max()), "points": len(long)}


def drop_point(sols: list[Solution], fraction: float = 0.25) -> dict:
    """First θf where E/L has fallen by ``fraction`` from the first solution's."""
    e = np.array([s.energy_per_length() for s in sols])
    th = np.array([s.theta_f for s in sols])
    k = np.nonzero(e <= (1 - fraction) * e[0])[0]
    if k.size == 0 or k[0] == 0:
        return {}
    i = k[0]
    target = (1 - fraction) * e[0]
    th_star = th[i - 1] + (th[i] - th[i - 1]) * (e[i - 1] - target) / (e[i - 1] - e[i])
    return {"fraction": fraction, "theta_f_over_pi": float(th_star / math.pi)}


def match_1p2075(sols: list[Solution], target: float = 1.2075) -> dict:
    """θf on the branch where E·200/L = target (Fig. `strip_comparison2`; docs/paper_notes.md,
    "1.2075 is an energy per length")."""
    f = [s.energy() * math.pi / s.theta_f - target for s in sols]  # 200/L = π/θf for R=200/π
    for a, b, fa, fb in zip(sols, sols[1:], f, f[1:], strict=False):
        if fa > 0 >= fb:
            cache = {}

            def g(th, a=a, cache=cache):
                s = shoot(SQRT_G0, th, a.C1, a.C2, guess=a)
                cache[th] = s
                return s.energy() * math.pi / th - target

            th = brentq(g, a.theta_f, b.theta_f, xtol=1e-12)
            s = cache.get(th) or shoot(SQRT_G0, th, a.C1, a.C2, guess=a)
            return {"theta_f": th, "theta_f_over_pi": th / math.pi, "E": s.energy(),
                    "E_200_over_L": s.energy() * math.pi / th, "L": s.length(),
                    "wavelength": s.wavelength(), "u4": s.u4, "phidot0": s.phidot0, "px": s.px}
    return {}


def helix_limit(C1: float, C2: float) -> dict:
    """Pure-torsion helix (φ̇ = 0, ψ̇² = 1/(g0 − 1)): equilibrium of Eq. `VAR4` with r̂1·x̂ = 1/√g0."""
    g0 = SQRT_G0**2
    psi2 = 1.0 / (g0 - 1.0)
    e = 0.5 * C2 * psi2  # E_MIN1 per unit θ
    u4 = -(C1 + C2) - C2 * psi2  # from J = 0
    px = (u4 + C1) * math.sqrt(psi2) * math.sqrt(1 + psi2)
    scale = strip_energy_scale(PAPER_T, PAPER_W, PAPER_R)
    return {"psidot": math.sqrt(psi2), "E_min1_per_theta": e, "u4": u4, "px": px,
            "H": 0.5 * C2 * psi2 - px / SQRT_G0 + u4,
            "E_200_over_L": scale * e * math.pi, "E_per_length": scale * e / PAPER_R}


def plots(rows, sols_by_key, helix, out: Path):
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for (method, c1, c2), _ in sols_by_key.items():
        rr = [r for r in rows if r["method"] == method and r["C1"] == c1 and r["C2"] == c2]
        x = [r["theta_f_over_pi"] for r in rr]
        style = "-" if method.endswith("multi") else "--"
        lab = f"{c1:g}:{c2:g} {method}"
        ax1.plot(x, [r["E"] for r in rr], style, label=lab)
        ax2.plot(x, [r["E_200_over_L"] for r in rr], style, label=lab)
    for (c1, c2), h in helix.items():
        ax2.axhline(h["E_200_over_L"], color="gray", lw=0.8, ls=":")
        ax2.text(0.02, h["E_200_over_L"], f"helix {c1:g}:{c2:g}", fontsize=7,
                 transform=ax2.get_yaxis_transform(), va="bottom")
    ax2.axhline(1.2075, color="k", lw=0.6, ls="-.")
    ax1.set(xlabel="θf / π", ylabel="E  [K a³], L = Rθf", xscale="log", yscale="log")
    ax2.set(xlabel="θf / π", ylabel="E·200/L  [K a³]", xscale="log")
    ax1.legend(fontsize=7)
    ax2.legend(fontsize=7)
    fig.suptitle("√g0 = 4/3 branch of Eq. VAR4, R = 200/π")
    fig.tight_layout()
    fig.savefig(out / "energy.png", dpi=130)
    plt.close(fig)

    multi = {k: v for k, v in sols_by_key.items() if k[0].endswith("multi")}
    fig, axes = plt.subplots(len(multi), 1, figsize=(11, 2.6 * len(multi)), squeeze=False)
    for ax, ((method, c1, c2), sols) in zip(axes[:, 0], multi.items(), strict=True):
        picks = sorted({0, len(sols) // 3, 2 * len(sols) // 3, len(sols) - 1})
        for k in picks:
            s = sols[k]
            th = np.linspace(0.0, s.theta_f, 1500)
            l_m3 = s.frame(th, R=PAPER_R)[0]
            ax.plot(l_m3[:, 0] - l_m3[-1, 0] / 2, l_m3[:, 1], lw=0.8,
                    label=f"θf={s.theta_f / math.pi:.2f}π")
        ax.set(title=f"{c1:g}:{c2:g} {method}: centre line l^y vs l^x", aspect="equal")
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(out / "shapes.png", dpi=130)
    plt.close(fig)

    # φ̇, ψ̇ of the longest multiple-shooting solutions, and their arrays
    fig, ax = plt.subplots(figsize=(11, 3.5))
    arrays = {}
    for c1, c2 in sorted({(c1, c2) for _, c1, c2 in sols_by_key}, reverse=True):
        s = max((v[-1] for (_, a, b), v in sols_by_key.items() if (a, b) == (c1, c2)),
                key=lambda sol: sol.theta_f)
        th = np.linspace(0.0, s.theta_f, 4001)
        y_m13 = s.state(th)
        key = f"C{c1:g}_{c2:g}"
        arrays.update({f"{key}_theta": th, f"{key}_state": y_m13})
        ax.plot(th / math.pi, y_m13[:, 2], label=f"φ̇  {c1:g}:{c2:g}")
        ax.plot(th / math.pi, y_m13[:, 1], label=f"ψ̇  {c1:g}:{c2:g}")
    for h in helix.values():
        ax.axhline(-h["psidot"], color="gray", lw=0.6, ls=":")
        ax.axhline(h["psidot"], color="gray", lw=0.6, ls=":")
    ax.set(xlabel="θ / π", title="longest solutions: helix of torsion ±ψ̇_h between perversions")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "profiles.png", dpi=130)
    plt.close(fig)
    np.savez_compressed(out / "profiles.npz", **arrays)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--quick", action="store_true", help="short branches (about a minute)")
    ap.add_argument("--theta-max", type=float, default=None, help="stop at θf = this × π")
    ap.add_argument("--budget", type=float, default=None, help="seconds per branch and method")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    theta_max = (args.theta_max or (3.0 if args.quick else 40.0)) * math.pi
    budget = args.budget or (20.0 if args.quick else 150.0)
    logf = open(args.out / "log.txt", "w")

    def log(msg):
        print(msg, flush=True)
        logf.write(msg + "\n")
        logf.flush()

    rows, sols_by_key, summary = [], {}, {"sqrt_g0": SQRT_G0, "branches": {}}
    helix = {}
    for C1, C2 in ((2.0, 3.0), (1.0, 1.0)):
        helix[(C1, C2)] = helix_limit(C1, C2)
        u4, ph, px, th0 = analytic_initial_values(SQRT_G0, C1, C2)
        summary[f"analytic_start {C1:g}:{C2:g}"] = {"u4": u4, "phidot0": ph, "px": px,
                                                    "theta_f": th0}
        start = None
        for method in ("natural-single", "arclength-single", "arclength-multi", "insert-multi"):
            stop = min(theta_max, 6 * math.pi) if method == "arclength-multi" else theta_max
            if method == "insert-multi" and start.theta_f >= theta_max:
                continue
            sols = run_branch(method, C1, C2, stop, budget, rows, log, start=start)
            start = sols[-1] if method == "arclength-multi" else None
            sols_by_key[(method, C1, C2)] = sols
            e = [s.energy_per_length() for s in sols]
            summary["branches"][f"{C1:g}:{C2:g} {method}"] = {
                "solutions": len(sols),
                "theta_f_over_pi_first": sols[0].theta_f / math.pi,
                "theta_f_over_pi_reached": sols[-1].theta_f / math.pi,
                "E_per_length_monotone_decreasing": bool(np.all(np.diff(e) < 0)),
                "E_200_over_L_first": sols[0].energy() * math.pi / sols[0].theta_f,
                "E_200_over_L_last": sols[-1].energy() * math.pi / sols[-1].theta_f,
                "max_periodicity_residual": max(s.max_periodicity_residual for s in sols),
                "max_H_drift": max(s.H_drift for s in sols),
                "psidot_zero_counts": sorted({len(s.psidot_zeros()) for s in sols}),
                "min_self_distance": min(self_distance(s) for s in sols[:: max(1, len(sols)
                                                                                // 20)]),
                "last": sols[-1].todict(),
            }
        full = sols_by_key[("arclength-multi", C1, C2)] + sols_by_key.get(
            ("insert-multi", C1, C2), [])[1:]
        summary[f"asymptotics {C1:g}:{C2:g}"] = asymptotics(full, helix[(C1, C2)])
        summary[f"25% drop {C1:g}:{C2:g}"] = drop_point(full)
    multi23 = sols_by_key[("arclength-multi", 2.0, 3.0)]
    try:
        summary["match_1.2075"] = match_1p2075(multi23)
    except (ShootingError, ValueError) as err:
        summary["match_1.2075"] = {"error": str(err)}
    log(f"1.2075 match: {summary['match_1.2075']}")
    summary["helix_limit"] = {f"{c1:g}:{c2:g}": h for (c1, c2), h in helix.items()}
    for key, h in summary["helix_limit"].items():
        log(f"helix limit {key}: {h}")

    with open(args.out / "branch.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=COLUMNS)
        wr.writeheader()
        wr.writerows(rows)
    with open(args.out / "summary.json", "w") as fh:
        json.dump(summary, fh, indent=1, default=float)
    plots(rows, sols_by_key, helix, args.out)
    log(f"wrote {args.out}/branch.csv, summary.json, energy.png, shapes.png, profiles.png")


if __name__ == "__main__":
    main()
