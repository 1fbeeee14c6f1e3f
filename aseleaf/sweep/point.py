"""One point of a sweep on its worker: relax its config stage by stage and measure the result.

:func:`run_point` is the science of ``aseleaf sweep``; :mod:`aseleaf.sweep.run`
sends it to Dask workers and writes what it returns into ase.db
(:mod:`aseleaf.sweep.db`). A run that raises comes back as a "failed" result
with its error, and the sweep goes on.
"""

from __future__ import annotations

import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

from ..config import RunConfig

__all__ = ["run_point", "measures"]


def _one_thread() -> None:
    """Numba to one thread in this worker, whatever environment it was started with."""
    import numba

    numba.set_num_threads(1)


def run_point(config: RunConfig) -> dict[str, Any]:
    """Relax one point's config and measure it: a dict for :func:`aseleaf.sweep.db.write_result`.

    [relax] first, then each [[stage]] of the config from where the last ended;
    ``energy``, ``fmax``, ``converged`` and the measures are the final state's,
    ``steps`` the sum over the stages, and with stages, ``stages`` one record a
    stage (a named one with the measures at its end). Never raises for a failed
    run: ``status`` is then "failed" and ``error`` the exception's type,
    message and last frame.
    """
    from ..errors import RelaxDiverged

    _one_thread()
    t0, atoms = time.perf_counter(), None
    try:
        atoms = config.build()
        with tempfile.TemporaryDirectory(prefix="aseleaf-point-") as tmp:
            res, stages, frames = _relax_stages(atoms, config, Path(tmp))
            found = measures(atoms, frames)
    except Exception as exc:
        where = traceback.extract_tb(exc.__traceback__)[-1]
        kind = "diverged" if isinstance(exc, RelaxDiverged) else type(exc).__name__
        return {"status": "failed", "error": f"{kind}: {exc} ({Path(where.filename).name}:"
                f"{where.lineno})", "atoms": _snapshot(atoms, with_results=False),
                "wall_s": time.perf_counter() - t0}
    out = {"status": "done", "atoms": _snapshot(atoms), "converged": bool(res.converged),
           "fmax": res.fmax, "steps": stages[-1]["steps"], "energy": res.energy,
           "wall_s": time.perf_counter() - t0, "measures": found}
    if config.stages:
        out["stages"] = stages
    return out


def _relax_stages(atoms, config: RunConfig, folder: Path):
    """Stage 0 ([relax]) from its start, then every [[stage]] from the current positions:
    (last RelaxResult, one record a stage, [(trajectory, first step)] of all frames)."""
    from ..relax import relax

    r = config.relax
    common = {"free_period": r["free_period"], "progress": False, "handle_signals": False}
    frames, records, total, res = [], [], 0, None
    for k, st in enumerate([{**r, "name": None}, *config.stages]):
        traj = folder / f"stage{k}.traj"
        start = ({"initial": r["initial"], "seed": r["seed"], "noise": r["noise"],
                  "start_options": config.start} if k == 0 else {"initial": "current"})
        res = relax(atoms, fmax=st["fmax"], steps=st["steps"], optimizer=st["optimizer"],
                    trajectory=traj, maxstep=st["maxstep"], traj_interval=st["traj_interval"],
                    **start, **common)
        frames.append((traj, total))
        total += res.steps
        rec = {"stage": k, "name": st.get("name"), "optimizer": st["optimizer"],
               "target_fmax": st["fmax"], "energy": res.energy, "fmax": res.fmax,
               "converged": bool(res.converged), "stage_steps": res.steps, "steps": total}
        if st.get("name"):
            rec["measures"] = measures(atoms)
        records.append(rec)
    return res, records, frames


def _snapshot(atoms, with_results: bool = True):
    """A copy of ``atoms`` with its energy and forces in a single-point calculator."""
    if atoms is None:
        return None
    from ase.calculators.singlepoint import SinglePointCalculator

    out = atoms.copy()
    if with_results:
        out.calc = SinglePointCalculator(out, energy=float(atoms.get_potential_energy()),
                                         forces=atoms.get_forces())
    return out


def measures(atoms, trajectories=None) -> dict[str, Any]:
    """What a relaxed sheet's geometry has: the rim of a cylinder, the period of a strip.

    Cylinders: ``bound`` (Eq. `G-B6` at y = 0), ``ripples``, ``dominant_mode``,
    ``amplitude``, ``rim_radius``, ``height_ptp`` (:func:`aseleaf.flower.diagnose`)
    and, from the frames of ``trajectories`` (a path, or (path, first step)
    pairs of the stages in order), ``onset_ripples`` and ``onset_step``: the
    first frame whose rim has ripples and an amplitude of at least
    :data:`aseleaf.flower.buckle.ONSET_AMPLITUDE` a (0 and -1 if none). x-periodic strips:
    ``period``.
    """
    sheet = atoms.calc.parameters["sheet"]
    if sheet["geometry"] == "cylinder":
        from .. import flower

        d = flower.diagnose(atoms)
        out = {k: d[k] for k in ("bound", "bound_mid", "ripples", "dominant_mode", "amplitude",
                                 "rim_radius", "height_ptp")}
        out["splay"] = d["rim_planarity"]["splay"]
        if trajectories is not None:
            if isinstance(trajectories, str | Path):
                trajectories = [(trajectories, 0)]
            out.update(_onset(trajectories, atoms))
        return out
    return {"period": float(atoms.cell[0, 0])} if atoms.pbc[0] else {}


def _onset(trajectories, atoms) -> dict[str, int]:
    """The first frame of the (trajectory, first step) pairs (positions on ``atoms``'s
    lattice) with ripples (:func:`aseleaf.flower.buckle.first_onset`); its step counted from the
    first stage's start."""
    from ase.io.trajectory import Trajectory

    from .. import flower
    from ..flower.buckle import first_onset

    a = float(atoms.calc.parameters["sheet"].get("a", 1.0))
    probe = atoms.copy()  # keeps the material coordinates the rim is found by
    probe.calc = atoms.calc

    def rows():
        for path, first in trajectories:
            with Trajectory(str(path)) as traj:
                for frame in traj:
                    probe.positions = frame.positions
                    yield {**flower.rim_measures(probe), "step": first + int(frame.info["step"])}

    onset = first_onset(rows(), a)
    if onset is None:
        return {"onset_ripples": 0, "onset_step": -1}
    return {"onset_ripples": onset["ripples"], "onset_step": onset["step"]}
