"""Fits and pictures of the edge-scaling sweeps (issue 24), from their database.

    python examples/edge_scaling/analyse.py edge.db [--out examples/output/edge_scaling]

A point is one sheet (layers, ℓ, s); its rows are its wave starts. For each
point this takes

* the lowest state: the row of lowest energy, its edge mode m and λ_edge = λ/m
  (λ the period), flagged when λ_min of its Hessian is negative (a saddle);
* box-limited: the lowest state has one wave a period (or none), so its λ is
  the period's, a lower bound, and the point is left out of the fits;
* λ*: E(m), the lowest energy among the rows ending with m waves at the edge,
  has a discrete minimum at m₀; a parabola through m₀ − 1, m₀, m₀ + 1 puts the
  minimum at m* and λ* = λ/m* (λ* = λ_edge when a neighbour is missing).

It fits log λ* = c + α log t + β log ℓ + γ log s by least squares over the
points (t from :func:`aseleaf.plate.thickness`), with uncertainties from 2,000
bootstrap resamplings of each point's starts; it lists the generations of the
lowest states and their wave-number ratios, and compares with the theory of
docs/edge_scaling.md: λ = 4πℓ/s at the edge (Eq. `wavelength`; α = 0, β = 1,
γ = −1) and the local wave number m(y) = λ√g_xx(y)/(4πℓ).

Writes OUT/points.csv (one line a point), OUT/summary.json (the fits), and the
pictures OUT/lambda_vs_t.png, OUT/lambda_vs_ell.png, OUT/lambda_vs_s.png,
OUT/energy_vs_m.png and OUT/waves_vs_y.png.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np

import aseleaf
from aseleaf import generations
from aseleaf.plate import thickness
from aseleaf.sweep import db as sweep_db

SWEEPS = ("edge_t", "edge_s", "edge_ell", "edge_box")
#: the period in units of ℓ of the main sweeps; edge_box's 64 is the check of the box
BOX = 32
BOOTSTRAPS = 2000


def read(target: str) -> dict[tuple, list[dict]]:
    """The done rows of the edge sweeps by point (layers, ℓ, s, period/ℓ), each with its
    ``id``."""
    db = sweep_db.connect(target, must_exist=True)
    points: dict[tuple, list[dict]] = {}
    for row in db.select(status="done"):
        if row.get("sweep") not in SWEEPS:
            continue
        r = dict(row.key_value_pairs, id=row.id, energy=row.energy, natoms=row.natoms)
        r["m_start"] = json.loads(r["start_modes"])[0][0]
        for key in ("generations", "transitions"):  # lists are kept as JSON text
            r[key] = json.loads(r[key])
        box = round(r["sheet_nx"] / r["metric_ell"])
        points.setdefault((r["sheet_layers"], r["metric_ell"], r["metric_s"], box), []).append(r)
    return points


def lowest(rows: list[dict]) -> dict:
    return min(rows, key=lambda r: r["energy"])


def m_star(rows: list[dict]) -> float:
    """The minimum of E(m) over the edge modes the rows end in (module docstring)."""
    e_of_m: dict[int, float] = {}
    for r in rows:
        if r["edge_mode"] > 0:
            e_of_m[r["edge_mode"]] = min(r["energy"], e_of_m.get(r["edge_mode"], math.inf))
    if not e_of_m:
        return math.nan
    m0 = min(e_of_m, key=e_of_m.get)
    if m0 - 1 not in e_of_m or m0 + 1 not in e_of_m:
        return float(m0)
    em, e0, ep = e_of_m[m0 - 1], e_of_m[m0], e_of_m[m0 + 1]
    return m0 - 0.5 * (ep - em) / (ep - 2 * e0 + em)


def point_table(points: dict[tuple, list[dict]]) -> list[dict]:
    out = []
    for (layers, ell, s, box), rows in sorted(points.items()):
        best = lowest(rows)
        period = best["period"]
        ms = m_star(rows)
        out.append({
            "layers": layers, "t": thickness(layers), "ell": ell, "s": s, "box": box,
            "starts": len(rows),
            "period": period, "m_edge": best["edge_mode"],
            # one wave a period or none: λ is the box's (a lower bound), not the sheet's
            "box_limited": best["edge_mode"] <= 1,
            "lambda_edge": best.get("edge_wavelength"), "m_star": ms,
            # the wavelengths that round to m waves a period: λ/(m + ½) to λ/(m − ½)
            "lambda_lo": period / (best["edge_mode"] + 0.5) if best["edge_mode"] else math.nan,
            "lambda_hi": (period / (best["edge_mode"] - 0.5) if best["edge_mode"] > 1
                          else math.inf),
            "lambda_star": period / ms if ms > 0 else math.nan,
            "lambda_paper": 4 * math.pi * ell / s, "energy": best["energy"],
            "E_bending_fraction": best["E_bending"] / best["energy"],
            "E_stretching_fraction": best["E_stretching"] / best["energy"],
            "amplitude_edge": best["edge_amplitude"], "lambda_min": best["lambda_min"],
            "saddle": not best["minimum"], "overlaps": best["overlaps"],
            "generations": best["generations"], "transitions": best["transitions"],
            "m_starts": sorted(r["m_start"] for r in rows),
            "m_ends": [r["edge_mode"] for r in sorted(rows, key=lambda r: r["m_start"])],
            "energies": [round(r["energy"], 4) for r in sorted(rows, key=lambda r: r["m_start"])],
            "natoms": best["natoms"], "row_id": best["id"]})
    return out


def fit(table: list[dict], key: str = "lambda_star") -> dict:
    """Least-squares log λ = c + α log t + β log ℓ + γ log s over the points of period
    :data:`BOX`·ℓ whose lowest state has at least two waves a period (not box-limited)."""
    rows = [r for r in table if r["box"] == BOX and not r["box_limited"]
            and r[key] is not None and np.isfinite(r[key])]
    X = np.array([[1.0, math.log(r["t"]), math.log(r["ell"]), math.log(r["s"])] for r in rows])
    y = np.log([r[key] for r in rows])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    return {"c": coef[0], "alpha": coef[1], "beta": coef[2], "gamma": coef[3],
            "rms_log_residual": float(np.sqrt(np.mean(resid**2))), "points": len(rows)}


def bootstrap(points: dict[tuple, list[dict]], n: int = BOOTSTRAPS, seed: int = 0) -> dict:
    """Exponents' spread when each point's starts are resampled with replacement."""
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(n):
        resampled = {k: [rows[i] for i in rng.integers(0, len(rows), len(rows))]
                     for k, rows in points.items()}
        f = fit(point_table(resampled))
        draws.append([f["alpha"], f["beta"], f["gamma"]])
    d = np.array(draws)
    return {name: {"std": float(np.nanstd(d[:, i])),
                   "p16": float(np.nanpercentile(d[:, i], 16)),
                   "p84": float(np.nanpercentile(d[:, i], 84))}
            for i, name in enumerate(("alpha", "beta", "gamma"))}


def _cascade(modes: list[int]) -> list[int]:
    """The generations from the edge while the wave number falls (a cascade coarsens
    inwards; a rise near the far side, a free edge, ends it)."""
    out = modes[:1]
    for m in modes[1:]:
        if m >= out[-1]:
            break
        out.append(m)
    return out


def across_boxes(table: list[dict]) -> list[dict]:
    """The wavelength of each (layers, ℓ, s) measured in two periods: the wavelengths both
    lowest states allow, [max of the λ_lo, min of the λ_hi] (empty if they disagree)."""
    out = []
    for key in sorted({(r["layers"], r["ell"], r["s"]) for r in table}):
        rows = [r for r in table if (r["layers"], r["ell"], r["s"]) == key]
        if len(rows) < 2:
            continue
        lo, hi = max(r["lambda_lo"] for r in rows), min(r["lambda_hi"] for r in rows)
        # a state of period λ_P repeated twice is a state of period 2λ_P: per length of edge,
        # the lower of the two boxes' lowest states is the better wavelength found
        best = min(rows, key=lambda r: r["energy"] / r["period"])
        out.append({"layers": key[0], "t": rows[0]["t"], "ell": key[1], "s": key[2],
                    "boxes": [r["box"] for r in rows], "m_edge": [r["m_edge"] for r in rows],
                    "energy_per_length": [r["energy"] / r["period"] for r in rows],
                    "best_box": best["box"], "best_lambda_over_ell": (
                        best["lambda_edge"] / key[1] if best["lambda_edge"] else math.nan),
                    "lambda_lo": lo, "lambda_hi": hi, "consistent": lo <= hi,
                    "lambda_over_ell": 0.5 * (lo + hi) / key[1] if lo <= hi < math.inf
                    else math.nan, "lambda_paper_over_ell": 4 * math.pi / key[2]})
    return out


def generation_ratios(table: list[dict]) -> list[dict]:
    out = []
    for r in table:
        gens = _cascade([m for m in r["generations"] if m > 0])
        if len(gens) >= 2:
            out.append({"layers": r["layers"], "ell": r["ell"], "s": r["s"], "modes": gens,
                        "ratios": [a / b for a, b in zip(gens, gens[1:], strict=False)],
                        "transitions_over_ell": [y / r["ell"]
                                                 for y in r["transitions"][:len(gens) - 1]]})
    return out


def pictures(table: list[dict], f: dict, target: str, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []

    def law(t, ell, s):
        return math.exp(f["c"]) * t ** f["alpha"] * ell ** f["beta"] * s ** f["gamma"]

    for key, label, fixed in (("t", "thickness t / a", ("ell", "s")),
                              ("ell", "decay length ℓ / a", ("layers", "s")),
                              ("s", "edge stretch s", ("layers", "ell"))):
        fig, ax = plt.subplots(figsize=(6, 4.3))
        groups = sorted({tuple(r[k] for k in fixed) for r in table})
        for i, g in enumerate(groups):
            rows = [r for r in table if tuple(r[k] for k in fixed) == g]
            sel = sorted((r for r in rows if r["box"] == BOX), key=lambda r: r[key])
            other = [r for r in rows if r["box"] != BOX]
            if len(sel) < 2:
                continue
            if other:
                ax.plot([r[key] for r in other], [r["lambda_edge"] or np.nan for r in other],
                        "s", mfc="none", color=f"C{i}", ms=8)
            x = np.array([r[key] for r in sel])
            ok = np.array([not r["box_limited"] for r in sel])
            lam = np.array([r["lambda_star"] for r in sel])
            ax.plot(x[ok], lam[ok], "o", color=f"C{i}",
                    label=f"λ*  {fixed[0]}={g[0]:g}, {fixed[1]}={g[1]:g}")
            ax.plot(x[~ok], lam[~ok], "^", color=f"C{i}", ms=8)  # one wave: a lower bound
            ax.plot(x, [r["lambda_edge"] or np.nan for r in sel], "x", color=f"C{i}", ms=7)
            ax.plot(x, [law(r["t"], r["ell"], r["s"]) for r in sel], "-", color=f"C{i}", lw=1)
            ax.plot(x, [r["lambda_paper"] for r in sel], ":", color=f"C{i}", lw=1)
        from matplotlib.ticker import ScalarFormatter

        ax.set(xscale="log", yscale="log", xlabel=label, ylabel="wavelength at the edge / a")
        ax.set_title("λ* (o), the lowest state's λ (x), period 64ℓ (□), one wave a period (▲, a "
                     f"lower bound)\nfit (—): α = {f['alpha']:.2f}, β = {f['beta']:.2f}, "
                     f"γ = {f['gamma']:.2f};  Eq. wavelength 4πℓ/s (⋯)", fontsize=9)
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(ScalarFormatter())
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        ax.grid(alpha=0.3, which="both")
        paths.append(out / f"lambda_vs_{key}.png")
        fig.tight_layout()
        fig.savefig(paths[-1], dpi=130)
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4.3))
    for i, r in enumerate(table):
        if r["layers"] == 2 and r["s"] == 2.0:
            ends = sorted(zip(r["m_ends"], r["energies"], strict=True))
            ax.plot([m for m, _ in ends], [e / r["energy"] for _, e in ends], "o-",
                    color=f"C{i % 10}", label=f"ℓ = {r['ell']:g}")
    ax.set(xlabel="waves a period at the edge, at the end", ylabel="E / E of the lowest state",
           title="Energy of each start's end state (two layers, s = 2)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(out / "energy_vs_m.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=130)
    plt.close(fig)

    rich = max(table, key=lambda r: (sum(m > 0 for m in r["generations"]), r["ell"]))
    atoms = aseleaf.load(f"{target}@id={rich['row_id']}")
    rows = generations.dominant_modes(atoms)
    y_j, amp_jm = generations.row_spectrum(atoms)
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(10, 4.3))
    mmax = min(amp_jm.shape[1] - 1, 3 * max(rows["m"].max(), 1))
    im = a0.imshow(amp_jm[:, 1:mmax + 1].T, origin="lower", aspect="auto", cmap="magma",
                   extent=[y_j[0], y_j[-1], 0.5, mmax + 0.5])
    fig.colorbar(im, ax=a0, label="|d̂_m| / a")
    a0.set(xlabel="material y / a (edge at 0)", ylabel="waves a period m",
           title="row spectrum")
    a1.plot(y_j, rows["m"], "o", ms=3, label="dominant m of each row")
    metric = atoms.calc.parameters["metric"]
    sq = 1 + (rich["s"] - 1) * np.exp(-y_j / rich["ell"])
    a1.plot(y_j, rich["period"] * sq / (4 * math.pi * rich["ell"]), "-",
            label="m(y) = λ√g(y)/(4πℓ) (local Eq. wavelength)")
    a1.set(xlabel="material y / a", ylabel="waves a period",
           title=f"layers {rich['layers']}, ℓ = {rich['ell']:g}, s = {rich['s']:g}: "
                 f"generations {rich['generations']}")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    del metric
    paths.append(out / "waves_vs_y.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=130)
    plt.close(fig)
    return paths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db")
    ap.add_argument("--out", default="examples/output/edge_scaling")
    ap.add_argument("--bootstraps", type=int, default=BOOTSTRAPS)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    points = read(args.db)
    table = point_table(points)
    f, f_edge = fit(table), fit(table, "lambda_edge")
    spread = bootstrap(points, args.bootstraps)
    ratios = generation_ratios(table)
    boxes = across_boxes(table)
    summary = {"fit_lambda_star": f, "fit_lambda_edge": f_edge, "bootstrap": spread,
               "generations": ratios, "across_boxes": boxes, "points": len(table),
               "rows": sum(len(v) for v in points.values()),
               "largest_sheet_atoms": max(r["natoms"] for r in table)}
    with open(out / "points.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(table[0]))
        w.writeheader()
        w.writerows(table)
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    print(f"{len(table)} points, {summary['rows']} rows")
    print("layers   t      ell   s    box m_edge lambda_edge  m*     lambda*  4pi ell/s  bend  "
          "saddle  generations")
    for r in table:
        print(f"{r['layers']:>4} {r['t']:7.4f} {r['ell']:5g} {r['s']:4g} {r['box']:4d} "
              f"{r['m_edge']:6d}{'*' if r['box_limited'] else ' '}"
              f"{(r['lambda_edge'] or math.nan):10.2f} {r['m_star']:6.2f} {r['lambda_star']:9.2f}"
              f" {r['lambda_paper']:9.2f} {r['E_bending_fraction']:5.2f} {str(r['saddle']):>6}"
              f"  {r['generations']}")
    for name, ff in (("lambda*", f), ("lambda_edge", f_edge)):
        print(f"fit {name}: alpha = {ff['alpha']:.3f}, beta = {ff['beta']:.3f}, "
              f"gamma = {ff['gamma']:.3f}, alpha + beta = {ff['alpha'] + ff['beta']:.3f}, "
              f"rms log residual {ff['rms_log_residual']:.3f} over {ff['points']} points")
    print("bootstrap over starts (std): " + ", ".join(
        f"{k} {v['std']:.3f}" for k, v in spread.items()))
    for b in boxes:
        print(f"two periods, layers {b['layers']} ell {b['ell']:g} s {b['s']:g}: m {b['m_edge']} "
              f"at {b['boxes']} ell -> lambda in [{b['lambda_lo']:.1f}, {b['lambda_hi']:.1f}]"
              f" = {b['lambda_over_ell']:.2f} ell (4 pi ell/s = "
              f"{b['lambda_paper_over_ell']:.2f} ell, 4 pi ell = 12.57 ell); E per length "
              f"{[round(e, 4) for e in b['energy_per_length']]}: lowest at {b['best_box']} ell, "
              f"lambda = {b['best_lambda_over_ell']:.2f} ell")
    for g in ratios:
        print(f"generations layers {g['layers']} ell {g['ell']:g} s {g['s']:g}: {g['modes']} "
              f"ratios {[round(x, 3) for x in g['ratios']]} transitions/ell "
              f"{[round(x, 2) for x in g['transitions_over_ell']]}")
    for p in pictures(table, f, args.db, out):
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
