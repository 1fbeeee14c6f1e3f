"""One point of a sweep on its worker: relax its config stage by stage and measure the result.

:func:`run_point` is the science of ``aseleaf sweep``; :mod:`aseleaf.sweep.run`
sends it to Dask workers and writes what it returns into ase.db
(:mod:`aseleaf.sweep.db`). A run that raises comes back as a "failed" result
with its error, and the sweep goes on.
"""

from __future__ import annotations

import contextlib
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


def run_point(config: RunConfig, stability: bool = False,
              folder: str | Path | None = None) -> dict[str, Any]:
    """Relax one point's config and measure it: a dict for :func:`aseleaf.sweep.db.write_result`.

    [relax] first, then each [[stage]] of the config from where the last ended
    (:func:`aseleaf.stages.run_stages`); ``energy``, ``fmax``, ``converged`` and the
    measures are the final state's, ``steps`` the sum over the stages, and with
    stages, ``stages`` one record a stage (a named one with the measures at its
    end).

    Parameters
    ----------
    config : RunConfig
        The point's validated config.
    stability : bool, optional
        The measures also hold ``lambda_min``, the lowest non-rigid eigenvalue of the
        Hessian (𝒦/a), and ``minimum`` (False: a saddle)
        (:func:`aseleaf.stability.stability`).
    folder : str or pathlib.Path or None, optional
        Where the stages' trajectories and checkpoints go, resumed from if a stopped
        sweep left them there (default: a temporary folder).

    Returns
    -------
    dict
        ``status`` "done", ``atoms`` (a copy with its energy and forces in a
        single-point calculator), ``converged``, ``fmax`` (𝒦a²), ``steps``, ``energy``
        (𝒦a³), ``wall_s`` (s), ``measures`` (:func:`measures`) and, with stages,
        ``stages``. Never raises for a failed run: ``status`` is then "failed",
        ``error`` the exception's type, message and last frame, with ``atoms`` (None
        if the sheet was not built) and ``wall_s``.
    """
    from ..errors import RelaxDiverged

    _one_thread()
    t0, atoms = time.perf_counter(), None
    try:
        atoms = config.build()
        with _folder(folder) as where:
            run = _relax_stages(atoms, config, where, resume=folder is not None)
            found = measures(atoms, run.frames, stability=stability)
    except Exception as exc:
        where = traceback.extract_tb(exc.__traceback__)[-1]
        kind = "diverged" if isinstance(exc, RelaxDiverged) else type(exc).__name__
        return {"status": "failed", "error": f"{kind}: {exc} ({Path(where.filename).name}:"
                f"{where.lineno})", "atoms": _snapshot(atoms, with_results=False),
                "wall_s": time.perf_counter() - t0}
    res = run.result
    out = {"status": "done", "atoms": _snapshot(atoms), "converged": bool(res.converged),
           "fmax": res.fmax, "steps": run.steps, "energy": res.energy,
           "wall_s": time.perf_counter() - t0, "measures": found}
    if config.stages:
        out["stages"] = [_record(st) for st in run.stages]
    return out


@contextlib.contextmanager
def _folder(folder: str | Path | None):
    """``folder`` (created), or a temporary folder removed afterwards."""
    if folder is None:
        with tempfile.TemporaryDirectory(prefix="aseleaf-point-") as tmp:
            yield Path(tmp)
    else:
        Path(folder).mkdir(parents=True, exist_ok=True)
        yield Path(folder)


def _relax_stages(atoms, config: RunConfig, folder: Path, resume: bool):
    """Every stage of ``config`` into ``folder``, without progress or signal handlers (a
    worker's), the measures of a named stage in its record."""
    from ..stages import run_stages

    def named(at, rec):
        if rec["name"]:
            rec["measures"] = measures(at)

    return run_stages(atoms, config, folder, resume=resume, progress=False,
                      handle_signals=False, on_stage=named)


#: the keys of a stage's record in a sweep row's data
RECORD_KEYS = ("stage", "name", "optimizer", "target_fmax", "energy", "fmax", "converged",
               "stage_steps", "steps", "measures")


def _record(stage: dict[str, Any]) -> dict[str, Any]:
    return {k: stage[k] for k in RECORD_KEYS if k in stage}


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


def measures(atoms, trajectories=None, stability: bool = False) -> dict[str, Any]:
    """What a relaxed sheet's geometry has: the rim of a cylinder, the waves of a strip.

    Cylinders: ``bound`` (Eq. `G-B6` at y = 0), ``ripples``, ``dominant_mode``,
    ``amplitude``, ``rim_radius``, ``height_ptp`` (:func:`aseleaf.flower.diagnose`)
    and, from the frames of ``trajectories`` (a path, or (path, first step)
    pairs of the stages in order), ``onset_ripples`` and ``onset_step``: the
    first frame whose rim has ripples and an amplitude of at least
    :data:`aseleaf.flower.buckle.ONSET_AMPLITUDE` a (0 and -1 if none). x-periodic strips:
    ``period``, ``overlaps`` (:func:`aseleaf.contact.overlaps`), the energy split
    ``E_stretching``, ``E_bending``, ``E_remainder``, ``E_interlayer``
    (:func:`aseleaf.plate.energy_split`), ``thickness`` (:func:`aseleaf.plate.thickness`)
    and, with the edge at y = 0 (``origin="edge"``), the waves of
    :func:`aseleaf.generations.edge_waves`.

    Parameters
    ----------
    atoms : ase.Atoms
        A relaxed sheet with a :class:`~aseleaf.calculator.LeafCalculator` attached.
    trajectories : str or pathlib.Path or list of tuple, optional
        For a cylinder: a trajectory path, or (path, first step) pairs of the stages in
        order, read for the onset of ripples; None: no ``onset_*`` measures.
    stability : bool, optional
        Add ``lambda_min`` (𝒦/a) and ``minimum`` of :func:`aseleaf.stability.stability`.

    Returns
    -------
    dict of str to Any
        The measures above (for a cylinder also ``bound_mid`` and ``splay``); empty for
        a sheet neither a cylinder nor x-periodic, without ``stability``.
    """
    sheet = atoms.calc.parameters["sheet"]
    out: dict[str, Any] = {}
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
    elif atoms.pbc[0]:
        from ..contact import overlaps
        from ..plate import energy_split, thickness

        out = {"period": float(atoms.cell[0, 0]), "overlaps": overlaps(atoms),
               "thickness": thickness(int(sheet.get("layers", 2)), float(sheet.get("a", 1.0)))}
        split = energy_split(atoms)
        out.update({f"E_{k}": v for k, v in split.items() if k != "total"})
        if sheet.get("origin") == "edge":
            from ..generations import edge_waves

            out.update(edge_waves(atoms))
    if stability:
        from ..stability import stability as lowest_modes

        st = lowest_modes(atoms, k=1)
        out.update(lambda_min=st.lowest, minimum=st.minimum)
    return out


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
