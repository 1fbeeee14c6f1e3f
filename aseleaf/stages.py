"""Staged relaxations: a config's [relax], then each [[stage]] from where the last ended.

:func:`run_stages` is the one loop over a :class:`~aseleaf.config.RunConfig`'s
stages. ``aseleaf relax`` runs it into its run folder and ``aseleaf sweep``
into each point's folder, so a stopped run or sweep resumes from the
checkpoints. Stage 0 writes ``leaf.traj`` and ``checkpoint.npz``, stage k ≥ 1
``leaf.stageK.traj`` and ``checkpoint.stageK.npz`` (:func:`stage_paths`). With
``resume``, a stage whose checkpoint exists continues from it: a finished one
returns at once, the stopped one goes on step for step, and the later ones
start from where it ends.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .config import RunConfig

__all__ = ["StagedRun", "run_stages", "stage_paths", "without_steps"]


@dataclass
class StagedRun:
    """What :func:`run_stages` did: the last stage's result, one record a stage run, and
    each stage's (trajectory, first step counted from the start of stage 0)."""

    result: Any  # aseleaf.relax.RelaxResult of the last stage run
    stages: list[dict[str, Any]]
    frames: list[tuple[Path, int]]

    @property
    def steps(self) -> int:
        """Steps of all the stages run."""
        return self.stages[-1]["steps"]


def stage_paths(folder: str | Path, k: int) -> tuple[Path, Path]:
    """(trajectory, checkpoint) of stage ``k`` in ``folder``."""
    folder = Path(folder)
    if k == 0:
        return folder / "leaf.traj", folder / "checkpoint.npz"
    return folder / f"leaf.stage{k}.traj", folder / f"checkpoint.stage{k}.npz"


def without_steps(config: dict[str, Any]) -> dict[str, Any]:
    """A config's dict without relax.steps, the one key a resumed run may change."""
    return {**config, "relax": {k: v for k, v in config["relax"].items() if k != "steps"}}


def run_stages(atoms, config: RunConfig, folder: str | Path, *, resume: bool = False,
               logfile: str | Path | None = None, progress: bool | None = None,
               handle_signals: bool = True,
               on_stage: Callable[[Any, dict[str, Any]], None] | None = None) -> StagedRun:
    """Relax ``atoms`` by [relax] (from its start) and then each [[stage]] of ``config``.

    Parameters
    ----------
    atoms : ase.Atoms
        ``config.build()``'s sheet; left at the last stage's state.
    config : RunConfig
        The validated config (:func:`aseleaf.config.parse_config`).
    folder : path
        Where the stages' trajectories and checkpoints go (it must exist).
    resume : bool
        Continue each stage whose checkpoint is in ``folder``.
    logfile, progress, handle_signals
        As :func:`aseleaf.relax`; ``handle_signals`` lets SIGINT/SIGTERM stop the
        stage in progress, after which no later stage runs.
    on_stage : callable, optional
        ``on_stage(atoms, record)`` after each stage, e.g. to add measures to the record.

    Returns
    -------
    StagedRun
        A record a stage run: ``stage``, ``name``, ``target_fmax``, the fields of
        :class:`~aseleaf.relax.RelaxResult`, ``stage_steps`` (its steps) and
        ``steps`` (the steps of all stages so far).

    Raises
    ------
    RelaxDiverged
        From the stage that diverged, with ``stage`` (its number) and
        ``stages`` (the records of the stages before it) set on the exception.
    """
    from .errors import RelaxDiverged
    from .relax import relax

    r = config.relax
    meta = {"config": without_steps(config.todict())}
    records: list[dict[str, Any]] = []
    frames: list[tuple[Path, int]] = []
    total, result = 0, None
    for k, st in enumerate([{**r, "name": None}, *config.stages]):
        traj, ckpt = stage_paths(folder, k)
        start = ({"initial": r["initial"], "seed": r["seed"], "noise": r["noise"],
                  "start_options": config.start} if k == 0 else {"initial": "current"})
        try:
            result = relax(atoms, fmax=st["fmax"], steps=st["steps"], optimizer=st["optimizer"],
                           trajectory=traj, logfile=logfile, free_period=r["free_period"],
                           maxstep=st["maxstep"], traj_interval=st["traj_interval"],
                           progress=progress, checkpoint=ckpt,
                           checkpoint_interval=r["checkpoint_interval"],
                           checkpoint_seconds=r["checkpoint_seconds"],
                           resume=resume and ckpt.exists(), handle_signals=handle_signals,
                           escape=r["escape"],
                           meta=meta if k == 0 else {**meta, "stage": k}, **start)
        except RelaxDiverged as exc:
            exc.stage, exc.stages = k, records
            raise
        frames.append((traj, total))
        total += result.steps
        rec = {"stage": k, "name": st.get("name"), "target_fmax": st["fmax"],
               **result.todict(), "stage_steps": result.steps, "steps": total}
        if on_stage is not None:
            on_stage(atoms, rec)
        records.append(rec)
        if result.interrupted:
            break
    return StagedRun(result=result, stages=records, frames=frames)
