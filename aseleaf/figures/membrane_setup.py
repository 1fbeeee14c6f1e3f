"""Fig. `Membrane_setup`: a sheet stretched at one edge, √g_xx = 0.7e^(−y/12) + 0.3e^(−y/36).

The sheet is nx × ny × 2 = 600 × 60 × 2 atoms (72,000), material y = 0 at the
edge (``origin="edge"``), so the metric is 1 at y = 0 and decays to
√g_far = √g_xx(y_far) ≈ 0.081 on the far side (y_far = 51.4 a, the last row of
the mid-surface).

Which edge is stretched. Only ratios of rest lengths along one row matter to
the shape, so the question is what holds the sheet. As in the paper's
numerical convention (Sec. V: g_xx is g0 at y = 0 and falls towards the
reference value on the far side; the strips of Fig. `strip_comparison` have
their ends held at λ = L/√g0), the far side is the reference: the strip is
x-periodic with period

    λ = L · √g_xx(y_far),   L = nx·a,

so the far edge is at its rest length and the edge at y = 0, whose rest
length is L, is longer than the bulk by √g_xx(0)/√g_xx(y_far) ≈ 12.3. With free
ends instead the rows would shorten freely and the sheet would coil in its
plane (a fan wound 1.5 times round) rather than ripple; that is not the figure.

How it is started. Starting flat at the full metric crushes the edge 12-fold
in x at once, and it crumples at the lattice scale. Two starts avoid that:

* ``start="waves"`` (the default): every row is laid at its rest length on
  a curve of bounded curvature (:func:`aseleaf.starts.waves`), each
  term A e^(−y/ℓ) of the metric giving one generation of m waves per period
  with that weight, ``waves`` = (m of the fast term ℓ = 12, m of the slow
  term ℓ = 36) = (6, 2); the optimizer (``optimizer``, LeafLBFGS) then
  relaxes the sheet at the paper's metric until fmax or ``final_steps``. Of
  the starts compared by ``examples/membrane_generations.py`` (with FIRE to
  fmax 1e-3) this one ends lowest (E = 38.15).
* ``start="ramp"``: the metric is ramped, the far side kept at rest and the
  edge at rest length L throughout: stage k = 1..``stages`` has
  √g_s = (1 − s) + s(0.7e^(−y/12) + 0.3e^(−y/36)) with period
  λ_s = L √g_s(y_far), the edge-to-bulk ratio 1/√g_s(y_far) rising
  geometrically to 12.3 (s = 1 is the paper's metric); on entering a stage
  the positions are scaled in x with the period; the optimizer relaxes each stage for
  ``stage_steps``, the last until fmax or ``final_steps``. The waves that
  form in the first stage are kept, squeezed, through all the others, so
  this start ends with one generation.

Runs are resumable: each stage is one :func:`aseleaf.relax` with a checkpoint
(``Membrane_setup.npz`` for the final stage, ``Membrane_setup_stageKK.npz``
for the ramp's others, saved every 500 steps and on a stop), and ``make``
resumes every stage whose checkpoint is in ``out``, refusing one saved from
another setup. The optimizer's state (L-BFGS history, FIRE's velocities)
survives a stop.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import mesh, plots
from ..calculator import fmax
from ..errors import InputError
from ..lattice import LAYER_SHIFT, ROW
from ..metric import Exponentials

LABEL = "Membrane_setup"
TERMS = ((0.7, 12.0), (0.3, 36.0))
#: "waves": the registry's wave start (aseleaf.starts.waves) at the paper's metric;
#: "ramp": the metric ramped in stages from the flat start (a schedule, not a shape)
STARTS = ("waves", "ramp")


@dataclass(frozen=True)
class Setup:
    """Size and schedule of the run. ``scale`` multiplies the decay lengths 12 and 36.

    Attributes
    ----------
    nx, ny : int
        Columns and rows (600 × 60 in the paper; two layers).
    scale : float
        Factor ℓ of the decay lengths 12 and 36 (units of a).
    stages : int
        Ramp stages from flat to the paper's metric (the ramp start).
    stage_steps, final_steps : int
        Step budgets of each ramp stage and of the last stage.
    traj_interval : int
        Steps between trajectory frames.
    fmax : float
        The force target, 𝒦a².
    optimizer : str
        An optimizer name (:mod:`aseleaf.optimize`).
    noise : float
        The start's noise amplitude (a).
    seed : int
        The noise's seed.
    start : {"waves", "ramp"}
        The start (:data:`STARTS`).
    waves : tuple of int
        Waves per period of each term of :data:`TERMS`, for the waves start.
    contact : dict or None
        The resolved self-contact parameters, or None for Eq. `energy2` alone.

    Raises
    ------
    aseleaf.errors.InputError
        If ``start`` is not one of :data:`STARTS`, or ``waves`` is not one wave
        number ≥ 1 per term.
    """

    nx: int = 600
    ny: int = 60
    scale: float = 1.0
    stages: int = 24
    stage_steps: int = 1000
    # the ramp start with contact took 98,728 steps after its stages (docs/results.md)
    final_steps: int = 150_000
    traj_interval: int = 1000
    fmax: float = 1e-4
    # relax()'s default: to fmax 1e-4 in 25,647 steps (E = 28.496) from the waves start, where
    # FIRE took 15,769 steps to reach 1e-3 at E = 82.16
    optimizer: str = "LeafLBFGS"
    noise: float = 0.01
    seed: int = 0
    start: str = "waves"
    # waves per period for each term of TERMS, the fast (ℓ = 12) and the slow (ℓ = 36): of the
    # starts tried by examples/membrane_generations.py, 6/2 relaxes to the lowest energy
    waves: tuple[int, ...] = (6, 2)
    # the self-contact term (aseleaf.contact), resolved; None: Eq. energy2 alone
    contact: dict[str, float] | None = None

    def __post_init__(self):
        if self.start not in STARTS:
            raise InputError(f"start must be one of {', '.join(map(repr, STARTS))}, "
                             f"not {self.start!r}")
        if len(self.waves) != len(TERMS) or any(int(m) < 1 for m in self.waves):
            raise InputError(f"waves must give {len(TERMS)} wave numbers ≥ 1 (one per term "
                             f"of the metric), not {self.waves!r}")

    def metric(self, s: float = 1.0) -> Exponentials:
        """√g_s = (1 − s) + s(0.7e^(−y/12ℓ) + 0.3e^(−y/36ℓ)), ℓ = ``scale``."""
        return Exponentials([(A * s, ell * self.scale) for A, ell in TERMS], offset=1.0 - s)

    @property
    def first_stage(self) -> int:
        """The stage a run starts in: 1 for the ramp, the last (the paper's metric) for waves."""
        return 1 if self.start == "ramp" else self.stages

    def wave_modes(self) -> list[tuple[int, float, float]]:
        """(m, A, ℓ) for :func:`aseleaf.starts.waves`: one generation per term."""
        return [(int(m), A, ell * self.scale) for m, (A, ell) in zip(self.waves, TERMS,
                                                                       strict=True)]

    @property
    def y_far(self) -> float:
        """Material y of the mid-surface's last row."""
        return (self.ny - 1) * ROW + 0.5 * LAYER_SHIFT

    @property
    def sqrt_gxx_far(self) -> float:
        """√g_xx at the far side, material y = :attr:`y_far`."""
        return float(sum(A * math.exp(-self.y_far / (ell * self.scale)) for A, ell in TERMS))

    @property
    def period(self) -> float:
        """λ = L √g_xx(y_far): the far side at its rest length."""
        return self.nx * self.sqrt_gxx_far

    @property
    def ratio(self) -> float:
        """√g_xx(0)/√g_xx(y_far): how much longer the edge is than the bulk."""
        return 1.0 / self.sqrt_gxx_far

    def stage(self, k: int) -> tuple[float, float]:
        """(s, period) of stage k = 1..stages: edge/bulk ratio ``ratio ** (k / stages)``."""
        if k >= self.stages:
            return 1.0, self.period
        r = self.ratio ** (k / self.stages)
        s = (1.0 - 1.0 / r) / (1.0 - self.sqrt_gxx_far)
        return s, self.nx / r


FULL = Setup()
#: quick: a sheet a fifth as long and a third as wide, decay lengths scaled with the width
#: FIRE: its 1500 steps still show both generations; LeafLBFGS's go deeper and leave the
#: fast one 0.58 a high at the edge (measured), as the full run's does at fmax 1e-4
QUICK = Setup(nx=120, ny=20, scale=1 / 3, stages=6, stage_steps=250, final_steps=1500,
              traj_interval=100, waves=(3, 1), optimizer="FIRE")
#: a run small enough for a test: 24 × 8 atoms, two ramp stages of 20 steps, 40 final steps
TINY = Setup(nx=24, ny=8, scale=1 / 6, stages=2, stage_steps=20, final_steps=40,
             traj_interval=10, waves=(2, 1))


def _stage_files(out: Path, setup: Setup, k: int) -> tuple[Path, Path]:
    """(trajectory, checkpoint) of stage k; the final stage's are Membrane_setup.traj/.npz."""
    stem = LABEL if k >= setup.stages else f"{LABEL}_stage{k:02d}"
    return out / f"{stem}.traj", out / f"{stem}.npz"


def _sheet(setup: Setup):
    """The sheet at the first stage's metric, in the start's shape."""
    import aseleaf

    s, period = setup.stage(setup.first_stage)
    options = {"modes": setup.wave_modes()} if setup.start == "waves" else {}
    return aseleaf.strip(setup.nx, setup.ny, setup.metric(s), period=period, origin="edge",
                         start="waves" if setup.start == "waves" else "flat",
                         noise=setup.noise, seed=setup.seed, contact=setup.contact, **options)


def _enter_stage(atoms, setup: Setup, s: float, period: float):
    """The calculator of stage (s, period); positions scaled in x with the period."""
    from aseleaf.calculator import LeafCalculator

    atoms.positions[:, 0] *= period / atoms.cell[0, 0]
    atoms.cell[0, 0] = period
    sheet = dict(atoms.calc.parameters["sheet"], period=period)
    atoms.calc = LeafCalculator(sheet=sheet, metric=setup.metric(s).todict(),
                                contact=setup.contact)
    return atoms


def run(out: Path, setup: Setup, progress: bool = False) -> tuple[Any, dict[str, Any]]:
    """Relax (or continue relaxing) the sheet of ``setup`` in ``out``; (atoms, state).

    Each stage is one :func:`aseleaf.relax` (through :func:`aseleaf.stages.run_stages`)
    with its own checkpoint, resumed when the checkpoint is there (a finished stage
    resumes to its end at once),
    so the optimizer keeps its state across a stop. ``state`` holds
    the steps, wall time (over every resumed part), one row per stage and the
    log (step, s, energy, fmax) every 10 steps.

    Parameters
    ----------
    out : pathlib.Path
        The run folder: stage trajectories and checkpoints.
    setup : Setup
        Size, schedule and start.
    progress : bool, default False
        Show progress.

    Returns
    -------
    atoms : ase.Atoms
        The relaxed sheet.
    state : dict
        ``setup``, ``steps``, ``wall_s``, ``resumed``, ``history`` (one row per
        stage), ``log``, ``done`` and ``converged``.

    Raises
    ------
    KeyboardInterrupt
        When SIGINT/SIGTERM stopped the run (its checkpoint is saved).
    """
    from ..settings import RelaxSettings
    from ..stages import run_stages

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    state: dict[str, Any] = {"setup": json.loads(json.dumps(asdict(setup))), "steps": 0,
                             "wall_s": 0.0, "resumed": False, "history": [], "log": []}
    ks = list(range(setup.first_stage, setup.stages + 1))
    settings = [RelaxSettings(optimizer=setup.optimizer, fmax=setup.fmax,
                              steps=setup.final_steps if k >= setup.stages else setup.stage_steps,
                              traj_interval=setup.traj_interval) for k in ks]
    state["resumed"] = any(_stage_files(out, setup, k)[1].is_file() for k in ks)
    atoms = _sheet(setup)
    run = run_stages(atoms, settings, paths=lambda i: _stage_files(out, setup, ks[i]),
                     resume=True, progress=progress,
                     meta=lambda i: {"figure": LABEL, "setup": state["setup"], "stage": ks[i]},
                     before=lambda at, i: _enter_stage(at, setup, *setup.stage(ks[i])))
    for i, (r, (_, first)) in enumerate(zip(run.results, run.frames, strict=True)):
        s, period = setup.stage(ks[i])
        state["log"] += [[first + st, s, e, f] for st, e, f in r.history]
        state["steps"] = first + r.steps
        state["wall_s"] += r.wall_s_total
        state["history"].append({"stage": ks[i], "s": s, "period": period,
                                 "steps": state["steps"], "energy": r.energy, "fmax": r.fmax,
                                 "wall_s": r.wall_s_total, "converged": r.converged})
    if run.interrupted:  # SIGINT/SIGTERM: the checkpoint is saved, stop here
        raise KeyboardInterrupt(f"saved at step {state['steps']}; run again to resume")
    state["done"], state["converged"] = True, bool(run.result.converged)
    return atoms, state


def waves(atoms, rows: tuple[int, ...] | None = None, top: int = 3) -> list[dict[str, Any]]:
    """Height spectrum of mid-surface rows along material x (waves per period).

    For each row: material y, rms height, the ``top`` strongest Fourier modes and the
    power-weighted mean mode (larger = shorter waves).

    Parameters
    ----------
    atoms : ase.Atoms
        An x-periodic aseleaf strip (:func:`aseleaf.mesh.height_modes`).
    rows : tuple of int, optional
        The mid-surface rows; default about ten, evenly spaced.
    top : int, default 3
        How many of the strongest modes to list.

    Returns
    -------
    list of dict
        Per row: ``row``, ``y`` (material, a), ``rms_height`` (a), ``modes``
        (waves per period, strongest first) and ``mean_mode``.

    Examples
    --------
    >>> import aseleaf
    >>> waves(aseleaf.strip(12, 4, "1", period=12.0), rows=(0,))[0]["rms_height"]
    0.0
    """
    Y_j, amp_jm = mesh.height_modes(atoms)
    z_ji = mesh.vertices(atoms)[:, 2].reshape(len(Y_j), -1)[:, :-1]
    ny = len(Y_j)
    out = []
    for j in rows if rows is not None else range(0, ny, max(1, ny // 10)):
        z = z_ji[j] - z_ji[j].mean()
        amp_m = amp_jm[j]
        power_m = amp_m[1:] ** 2
        order = np.argsort(amp_m[1:])[::-1][:top] + 1
        out.append({"row": int(j), "y": float(Y_j[j]), "rms_height": float(z.std()),
                    "modes": [int(m) for m in order],
                    "mean_mode": float((power_m * np.arange(1, len(amp_m))).sum()
                                       / max(power_m.sum(), 1e-300))})
    return out


def draw(atoms, setup: Setup, out: Path, state: dict[str, Any]) -> list[Path]:
    """The figure and its convergence plot.

    Above: a lit 3-D view of two periods, coloured by height. Below, left: the
    material plane coloured by height, y = 0 (the stretched edge) on the left as
    in the paper's lower panel (axes not to scale: x spans 600 a, y 51 a).
    Below, right: height along material rows y ≈ 0, w/6, w/3, w/2 (w the width).

    Parameters
    ----------
    atoms : ase.Atoms
        The relaxed sheet.
    setup : Setup
        Its setup (for the titles and the quick note).
    out : pathlib.Path
        The folder to write into.
    state : dict
        The run's state from :func:`run` (its ``log`` is the convergence plot).

    Returns
    -------
    list of pathlib.Path
        Membrane_setup.png, .pdf and Membrane_setup_convergence.png.
    """
    note = plots.quick_note(replace(setup, contact=None) != FULL, fmax(atoms.get_forces()),
                            state.get("converged", False), target=FULL.fmax)
    fig = plots.new_figure(figsize=(10.0, 10.5))
    gs = fig.add_gridspec(2, 2, height_ratios=[1.2, 1.0], width_ratios=[1.0, 1.25],
                          hspace=0.12, wspace=0.3, left=0.08, right=0.95, bottom=0.06, top=0.95)
    ax3 = fig.add_axes((0.0, 0.5, 0.92, 0.45), projection="3d")
    cax = fig.add_axes((0.93, 0.58, 0.015, 0.3))
    plots.render_sheet(atoms, ax3, color_by="height", elev=22, azim=-72, tiles=2,
                       colorbar=cax, zoom=1.7)
    ax3.set_title((f"Fig. Membrane_setup: {setup.nx} × {setup.ny} × 2 sheet, "
                   r"$\sqrt{g_{xx}} = 0.7e^{-y/12} + 0.3e^{-y/36}$, edge "
                   f"{setup.ratio:.3g}× the bulk" if setup.scale == 1 else
                   f"Fig. Membrane_setup (quick: {setup.nx} × {setup.ny} × 2, decay lengths × "
                   f"{setup.scale:.3g}), edge {setup.ratio:.3g}× the bulk")
                  + (", with self-contact" if setup.contact else "")
                  + (f"\n{note}" if note else ""), fontsize=10)
    ax = fig.add_subplot(gs[1, 0])
    plots.material_plane(atoms, ax, color_by="height", horizontal="y")
    ax.set_aspect("auto")
    ax.set_title("material plane, stretched edge y = 0 on the left", fontsize=10)
    axp = fig.add_subplot(gs[1, 1])
    nx, ny, _, _, _ = mesh.grid_shape(atoms)
    X_jv = mesh.vertices(atoms, material=True).reshape(ny, nx + 1, 3)
    z_jv = mesh.vertices(atoms)[:, 2].reshape(ny, nx + 1)
    for n, j in enumerate((0, ny // 6, ny // 3, ny // 2)):
        axp.plot(X_jv[j, :, 0], z_jv[j], lw=0.9, color=f"C{n}",
                 label=f"y = {X_jv[j, 0, 1]:.3g} a")
    axp.set_xlabel("material x / a")
    axp.set_ylabel("height z / a")
    axp.legend(fontsize=8, loc="upper right", ncols=2)
    axp.set_title("height along material rows", fontsize=10)
    files = [plots.save(fig, out / f"{LABEL}.{ext}") for ext in ("png", "pdf")]
    files.append(_convergence(state, out / f"{LABEL}_convergence.png"))
    return files


def _convergence(state: dict[str, Any], path: Path) -> Path:
    rows = np.asarray(state.get("log") or [[0, 0, np.nan, np.nan]], dtype=float)
    fig = plots.new_figure(figsize=(6.5, 5.0))
    ax_e, ax_f = fig.subplots(2, 1, sharex=True)
    ax_e.plot(rows[:, 0], rows[:, 2], lw=1)
    ax_e.set_ylabel(r"energy / $\mathcal{K}a^3$")
    ax_s = ax_e.twinx()
    ax_s.plot(rows[:, 0], rows[:, 1], color="0.6", lw=1, ls="--")
    ax_s.set_ylabel("growth s (dashed)")
    ax_f.semilogy(rows[:, 0], rows[:, 3], color="C3", lw=1)
    ax_f.set_ylabel(r"fmax / $\mathcal{K}a^2$")
    ax_f.set_xlabel("step")
    ax_e.set_title("Fig. Membrane_setup: growth of the edge, then relaxation", fontsize=10)
    return plots.save(fig, path)


def make(out: Path, quick: bool = False, setup: Setup | None = None,
         progress: bool = False, contact: bool | dict | None = None,
         start: str | None = None) -> dict[str, Any]:
    """Relax (resuming a run found in ``out``), draw and export Fig. `Membrane_setup`.

    ``contact`` (:mod:`aseleaf.contact`) relaxes with self-contact, ``start``
    ("waves" or "ramp") replaces the setup's; the summary reports the overlaps
    and self-intersections either way. The waves start passes through itself
    (its lobes overlap: 4,552 atoms at full size), which contact cannot undo
    where the mid-surfaces already cross; the ramp grows the lobes from flat,
    so with contact they never pass through each other.

    Parameters
    ----------
    out : pathlib.Path or str
        The folder to write into (created if missing); a run found there is
        resumed.
    quick : bool, default False
        :data:`QUICK` instead of :data:`FULL` (when ``setup`` is not given).
    setup : Setup, optional
        The size and schedule, overriding ``quick``.
    progress : bool, default False
        Show progress.
    contact : bool, dict or None, optional
        The self-contact option (:func:`aseleaf.contact.resolve`).
    start : {"waves", "ramp"}, optional
        Replaces the setup's start.

    Returns
    -------
    dict
        The sizes, period, √g_xx at both sides, start, optimizer, steps,
        energy (𝒦a³), fmax, wall time, the rows' :func:`waves`, the
        :func:`aseleaf.mesh.contact_report` measures, ``headline`` and
        ``files``.

    Raises
    ------
    aseleaf.errors.InputError
        If ``start`` or ``contact`` is not valid.
    """
    from ..contact import resolve

    out = Path(out)
    setup = setup or (QUICK if quick else FULL)
    if contact not in (None, False):
        setup = replace(setup, contact=resolve(contact))
    if start is not None:
        setup = replace(setup, start=start)
    atoms, state = run(out, setup, progress=progress)
    files = draw(atoms, setup, out, state)
    files.append(mesh.export(atoms, out / f"{LABEL}.glb", color_by="energy"))
    files += list(_stage_files(out, setup, setup.stages))
    steps = state["steps"]
    note = plots.quick_note(quick, fmax(atoms.get_forces()), state.get("converged", False),
                            target=FULL.fmax)
    measures = mesh.contact_report(atoms)
    return {
        "figure": LABEL, "nx": setup.nx, "ny": setup.ny, "n_atoms": len(atoms),
        "period": setup.period, "sqrt_gxx_edge": 1.0, "sqrt_gxx_far": setup.sqrt_gxx_far,
        "edge_to_bulk": setup.ratio, "start": setup.start, "wave_numbers": list(setup.waves),
        "optimizer": setup.optimizer, "stages": setup.stages if setup.start == "ramp" else 1,
        "steps": steps, "energy": float(atoms.get_potential_energy()),
        "fmax": fmax(atoms.get_forces()),
        "converged": bool(state.get("converged", False)), "wall_s": state["wall_s"],
        "wall_s_per_1000_steps": 1000 * state["wall_s"] / max(steps, 1),
        "resumed": bool(state.get("resumed", False)),
        "waves": waves(atoms), **measures,
        "headline": f"E = {atoms.get_potential_energy():.6f} K a^3 after {steps} "
                    f"{setup.optimizer} steps"
                    + (" with self-contact" if setup.contact else "")
                    + f", {measures['overlaps']} overlapping atoms"
                    + (f" ({note})" if note else ""),
        "files": [str(f) for f in files],
    }
