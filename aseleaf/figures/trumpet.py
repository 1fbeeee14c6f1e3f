"""Fig. `trumpet`: cylinders at (a) and far above (b) the Gauss–Bonnet bound, Eq. `G-B6`.

(a) √g_xx = 1/(1 + 2πy/300), R∞ = 300/2π (nx = 300): bound 1, the rim
splays out into a plane and does not ripple. (b) √g_xx = 1/(1 + y/2), same
R∞: bound 23.9, the rim ripples. Each panel starts on the tapered surface of
revolution nearest its metric (:func:`aseleaf.starts.taper_profile`: rows at
radius R∞√g_xx(y) where a unit-speed meridian allows, compressed where it does
not) with seeded noise, and relaxes through :func:`aseleaf.flower.buckle.buckle`
(FIRE, then LBFGS; the deep stage LeafNewton to a minimum). ``quick`` keeps
both metrics' character on nx = 96 (R∞ = 15.3): (a) k = 2π/96, bound 1; (b)
k = 1/2, bound 7.6.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from ase import Atoms

from .. import mesh, plots
from ..flower.buckle import buckle
from ..flower.gauss_bonnet import gauss_bonnet
from ..flower.rim import Rim, diagnose, rim_curve, rim_planarity, ripples

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: sizes and stopping rules (measured: see examples/trumpet.py). Each panel relaxes through
#: its stages (optimizer, fmax, steps); the panel's state is the end of the second stage
#: (fmax 1e-3 reached by FIRE, or finished by LBFGS), the third is the "deep" relaxation.
#: The deep stage is LeafNewton to fmax 1e-8, a minimum (ASE's LBFGS, capped at 10,000 steps,
#: stopped (b) at fmax 2.7e-3; LeafLBFGS's fmax 1e-4 state of (b) is a saddle, λ_min −9.4e-4).
FULL = {"nx": 300, "ny": {"a": 40, "b": 40}, "k_b": 0.5, "every": 400,
        "stages": {"a": (("FIRE", 1e-3, 3000), ("LBFGS", 1e-3, 20_000),
                         ("LeafNewton", 1e-8, 200_000)),
                   "b": (("FIRE", 1e-3, 40_000), ("LBFGS", 1e-3, 20_000),
                         ("LeafNewton", 1e-8, 200_000))}}
QUICK = {"nx": 96, "ny": {"a": 12, "b": 10}, "k_b": 0.25, "every": 100,
         "stages": {"a": (("FIRE", 1e-3, 1000), ("LBFGS", 1e-3, 3000),
                          ("LeafNewton", 1e-8, 20_000)),
                    "b": (("FIRE", 1e-3, 3000), ("LBFGS", 1e-3, 1000),
                          ("LeafNewton", 1e-8, 20_000))}}
SEED = 0
NOISE = 1e-2
PANEL_STAGE = 1  # the stage whose end is the panel's picture and trumpet_<name>.traj


def run_panel(name: str, nx: int, ny: int, k: float, out: Path, sizes: dict[str, Any],
              layers: int = 2, seed: int = SEED,
              contact: dict | None = None) -> tuple[Any, dict[str, Any]]:
    """Build, relax and measure one panel; writes trumpet_<name>.traj and trumpet_<name>_deep.traj.

    Each stage is checkpointed in ``out/.trumpet_<name>``, so a stopped figure
    resumes where it stopped when made again into the same folder.

    Returns the Atoms at the panel's state (the end of stage :data:`PANEL_STAGE`)
    and a summary; the deep stage's numbers are under ``"deep"``. ``contact``
    relaxes with the self-contact term of :mod:`aseleaf.contact`.

    Parameters
    ----------
    name : str
        The panel, "a" or "b" (a key of ``sizes["stages"]``).
    nx, ny : int
        Columns (around the cylinder) and rows.
    k : float
        The rate of the metric √g_xx = 1/(1 + k y) (:class:`aseleaf.metric.Inverse`).
    out : pathlib.Path
        The folder to write into.
    sizes : dict
        :data:`FULL` or :data:`QUICK`: the stages (optimizer, fmax, steps) and
        how often the rim is measured (``every``).
    layers : int, default 2
        Layers of the sheet.
    seed : int, default :data:`SEED`
        The start's noise seed.
    contact : dict, optional
        The resolved self-contact parameters.

    Returns
    -------
    panel : ase.Atoms
        The sheet at the end of stage :data:`PANEL_STAGE`.
    summary : dict
        The rim's measures (R∞, the bound of Eq. `G-B6`, ripples, dominant
        mode, amplitude, planarity, Gauss–Bonnet), onset, energy (𝒦a³),
        steps, fmax, per-stage rows, the ``deep`` stage's numbers (λ_min of
        the Hessian among them), the history and the contact report.
    """
    from ase.io import read
    from ase.io.trajectory import Trajectory

    import aseleaf
    from aseleaf.metric import Inverse
    from aseleaf.stability import stability

    atoms = aseleaf.cylinder(nx, ny, Inverse(k), layers=layers, noise=NOISE, seed=seed,
                             start="taper", contact=contact)
    stages = sizes["stages"][name]
    panel_traj = out / f"trumpet_{name}.traj"
    state = out / f".trumpet_{name}"  # stage checkpoints and trajectories: a rerun resumes
    trajs = [state / f"stage{i}.traj" for i in range(PANEL_STAGE + 1)]
    trajs += [out / f"trumpet_{name}_deep.traj"] if len(stages) == PANEL_STAGE + 2 else [
        out / f"trumpet_{name}_stage{i}.traj" for i in range(PANEL_STAGE + 1, len(stages))]
    run = buckle(atoms, stages=stages, trajectories=trajs, every=sizes["every"],
                 checkpoint_dir=state)
    with Trajectory(str(panel_traj), "w") as fh:
        for i, path in enumerate(trajs[:PANEL_STAGE + 1]):
            for frame in read(path, ":")[(1 if i else 0):]:
                fh.write(frame)
    deep = atoms
    panel = aseleaf.load(panel_traj)
    d = diagnose(panel)
    st = run.stages[PANEL_STAGE]
    summary = {
        "trajectories": [str(panel_traj)] + [str(t) for t in trajs[PANEL_STAGE + 1:]],
        "nx": nx, "ny": ny, "layers": layers, "n_atoms": len(atoms), "k": k, "seed": seed,
        "R_inf": d["R_inf"], "bound": d["bound"], "bound_mid": d["bound_mid"],
        "ripples": d["ripples"], "dominant_mode": d["dominant_mode"],
        "amplitude": d["amplitude"], "onset_step": run.onset_step,
        "onset_ripples": run.onset_ripples, "energy": st["energy"],
        "steps": sum(s["steps"] for s in run.stages[:PANEL_STAGE + 1]), "fmax": st["fmax"],
        "converged": st["converged"],
        "stages": [{key: s[key] for key in ("optimizer", "steps", "energy", "fmax", "converged",
                                            "wall_s", "ripples", "dominant_mode", "amplitude",
                                            "rim_radius")} for s in run.stages],
        "wall_s": run.wall_s, "rim_planarity": d["rim_planarity"],
        "gauss_bonnet": d["gauss_bonnet"],
        "deep": {"ripples": ripples(deep), "energy": run.stages[-1]["energy"],
                 "lambda_min": stability(deep, k=1).lowest,
                 "fmax": run.stages[-1]["fmax"], "converged": run.stages[-1]["converged"],
                 "steps": run.steps, "rim_planarity": rim_planarity(deep),
                 "gauss_bonnet": gauss_bonnet(deep).todict()},
        "history": run.history, **mesh.contact_report(panel),
    }
    return panel, summary


def draw(atoms: Atoms, summary: dict[str, Any], stem: Path, title: str) -> list[Path]:
    """A shaded 3-D view of the mid-surface in the axis frame coloured by height along the axis
    (:func:`aseleaf.plots.render_sheet`), and the rim's height and radius against angle.

    Parameters
    ----------
    atoms : ase.Atoms
        A relaxed cylinder.
    summary : dict
        The panel's summary from :func:`run_panel` (quoted beside the rim).
    stem : pathlib.Path
        The files' path without suffix.
    title : str
        The 3-D view's title.

    Returns
    -------
    list of pathlib.Path
        ``stem`` with .png and .pdf.
    """
    rim = rim_curve(atoms)
    height_i = (atoms.positions - rim.center_3) @ rim.axis_3
    vmin, vmax = np.percentile(mesh.vertex_values(atoms, height_i), [1, 99])
    fig = plots.new_figure(figsize=(10, 4.8))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    plots.render_sheet(atoms, ax, color_by=height_i, elev=28, azim=-60, vmin=vmin, vmax=vmax,
                       cmap="viridis", frame=(rim.center_3, rim.basis_33()),
                       label="height along the axis / a")
    ax.set_title(title, fontsize=10)
    _draw_rim(fig, rim, summary)
    fig.tight_layout()
    return [plots.save(fig, stem.with_suffix(suffix), dpi=130) for suffix in (".png", ".pdf")]


def _draw_rim(fig: Figure, rim: Rim, summary: dict[str, Any]) -> None:
    """The right half of a panel: the rim's height (top) and radius (bottom) against φ."""
    ax2 = fig.add_subplot(2, 2, 2)
    ax2.plot(rim.phi_r, rim.height_r, lw=0.9)
    mid = 0.5 * (rim.height_r.max() + rim.height_r.min())
    half = max(0.5 * np.ptp(rim.height_r) * 1.1, 1.0)  # a planar rim looks planar
    ax2.set_ylim(mid - half, mid + half)
    ax2.set_ylabel("rim height / a")
    ax2.set_title(f"{summary['ripples']} ripples (dominant mode {summary['dominant_mode']}); "
                  f"bound {summary['bound']:.3g}", fontsize=9)
    ax3 = fig.add_subplot(2, 2, 4, sharex=ax2)
    ax3.plot(rim.phi_r, rim.radius_r, lw=0.9, color="C1")
    ax3.axhline(summary["R_inf"], color="0.6", lw=0.8, ls="--", label="R∞")
    ax3.set_ylabel("rim radius / a")
    ax3.set_xlabel("angle about the axis φ")
    ax3.legend(fontsize=8, loc="best")


def make(out: Path, quick: bool = False, contact: bool | dict | None = None) -> dict[str, Any]:
    """Both panels of Fig. `trumpet` into ``out``: trajectories, pictures, meshes, summary.json.

    ``contact`` relaxes both with the self-contact term (:mod:`aseleaf.contact`).

    Parameters
    ----------
    out : pathlib.Path or str
        The folder to write into (created if missing); a stopped figure resumes.
    quick : bool, default False
        :data:`QUICK` sizes instead of :data:`FULL`.
    contact : bool, dict or None, optional
        The self-contact option (:func:`aseleaf.contact.resolve`).

    Returns
    -------
    dict
        ``quick``, ``contact``, the panels ``a`` and ``b`` (the summaries of
        :func:`run_panel`, with their ``quick_note``), ``headline`` and
        ``files``; also written to summary.json in ``out``.

    Raises
    ------
    aseleaf.errors.InputError
        If ``contact`` is not valid.
    """
    from ..contact import resolve

    contact = resolve(contact)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sizes = QUICK if quick else FULL
    nx = sizes["nx"]
    ks = {"a": 2 * math.pi / nx, "b": sizes["k_b"]}
    titles = {"a": f"(a) √g_xx = 1/(1 + 2πy/{nx})",
              "b": "(b) √g_xx = 1/(1 + y/2)" if sizes["k_b"] == 0.5 else
              f"(b) √g_xx = 1/(1 + {sizes['k_b']:g} y)"}
    summary: dict[str, Any] = {"quick": quick, "contact": contact, "files": []}
    for name in ("a", "b"):
        atoms, s = run_panel(name, nx, sizes["ny"][name], ks[name], out, sizes, contact=contact)
        files = [Path(t) for t in s["trajectories"]]
        note = plots.quick_note(quick, s["fmax"], s["converged"],
                                target=FULL["stages"][name][PANEL_STAGE][1])
        files += draw(atoms, s, out / f"trumpet_{name}",
                      f"{titles[name]}, R∞ = {s['R_inf']:.3g}, {nx}×{s['ny']}×2"
                      + (f"\n{note}" if note else ""))
        s["quick_note"] = note
        files.append(mesh.export(atoms, out / f"trumpet_{name}.glb"))
        summary[name] = s
        summary["files"] += [str(f) for f in files]
    summary["headline"] = "; ".join(
        f"({n}) bound {summary[n]['bound']:.3g}: {summary[n]['ripples']} ripples, "
        f"E = {summary[n]['energy']:.6f} K a^3, {summary[n]['overlaps']} overlapping atoms"
        + (f" ({summary[n]['quick_note']})" if summary[n]["quick_note"] else "")
        + f", deep {summary[n]['deep']['ripples']} ripples at E = "
          f"{summary[n]['deep']['energy']:.6f} (fmax {summary[n]['deep']['fmax']:.1e})"
        for n in ("a", "b"))
    path = out / "summary.json"
    summary["files"].append(str(path))
    path.write_text(json.dumps(summary, indent=1, default=float))
    return summary
