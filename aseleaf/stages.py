"""Staged relaxations: one relaxation after another, each from where the last ended.

:func:`run_stages` is the one loop over stages. ``aseleaf relax`` and each point of
``aseleaf sweep`` run a config's [relax] and [[stage]] tables through it, into
their folders, so a stopped run or sweep resumes from the checkpoints;
:func:`aseleaf.flower.buckle` runs its (optimizer, fmax, steps) stages and
Fig. `Membrane_setup` its ramp of metrics through it. A config's stage 0 writes
``leaf.traj`` and ``checkpoint.npz``, stage k ≥ 1 ``leaf.stageK.traj`` and
``checkpoint.stageK.npz`` (:func:`stage_paths`). With ``resume``, a stage whose
checkpoint exists continues from it: a finished one returns at once, the
stopped one goes on step for step, and the later ones start from where it ends.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .config import RunConfig
from .settings import RelaxSettings

__all__ = ["StagedRun", "run_stages", "stage_paths", "without_steps"]


@dataclass
class StagedRun:
    """What :func:`run_stages` did: one record and one :class:`~aseleaf.relax.RelaxResult` a
    stage run, and each stage's (trajectory, first step counted from the start of stage 0).

    Parameters
    ----------
    stages : list of dict
        One record a stage run: ``stage`` (k), ``name``, ``target_fmax``, the fields of
        :meth:`RelaxResult.todict`, ``stage_steps`` (this stage's steps) and ``steps``
        (the steps of stages 0..k together).
    results : list of RelaxResult
        One a stage run, in order.
    frames : list of tuple of (pathlib.Path, int)
        For each stage run, its trajectory and its first step counted from the start of
        stage 0.
    """

    stages: list[dict[str, Any]]
    results: list[Any]
    frames: list[tuple[Path, int]]

    @property
    def result(self):
        """The last stage's RelaxResult."""
        return self.results[-1]

    @property
    def steps(self) -> int:
        """Steps of all the stages run."""
        return self.stages[-1]["steps"]

    @property
    def interrupted(self) -> bool:
        return bool(self.result.interrupted)


def stage_paths(folder: str | Path, k: int) -> tuple[Path, Path]:
    """(trajectory, checkpoint) of a config's stage ``k`` in ``folder``.

    Parameters
    ----------
    folder : str or pathlib.Path
        The run's folder.
    k : int
        The stage: 0 the [relax] stage, k ≥ 1 the k-th [[stage]].

    Returns
    -------
    tuple of (pathlib.Path, pathlib.Path)
        ``leaf.traj`` and ``checkpoint.npz`` for stage 0, ``leaf.stage{k}.traj`` and
        ``checkpoint.stage{k}.npz`` after it.

    Examples
    --------
    >>> from aseleaf.stages import stage_paths
    >>> [p.name for p in stage_paths("run", 2)]
    ['leaf.stage2.traj', 'checkpoint.stage2.npz']
    """
    folder = Path(folder)
    if k == 0:
        return folder / "leaf.traj", folder / "checkpoint.npz"
    return folder / f"leaf.stage{k}.traj", folder / f"checkpoint.stage{k}.npz"


def without_steps(config: dict[str, Any]) -> dict[str, Any]:
    """A config's dict without relax.steps, the one key a resumed run may change.

    Parameters
    ----------
    config : dict
        A config as a dict (:meth:`RunConfig.todict`), with a ``relax`` table.

    Returns
    -------
    dict
        A shallow copy with ``relax`` copied without ``steps``; ``config`` is unchanged.

    Examples
    --------
    >>> from aseleaf.stages import without_steps
    >>> without_steps({"relax": {"steps": 10, "fmax": 0.001}})
    {'relax': {'fmax': 0.001}}
    """
    return {**config, "relax": {k: v for k, v in config["relax"].items() if k != "steps"}}


def run_stages(atoms, stages: RunConfig | Sequence[RelaxSettings],
               folder: str | Path | None = None, *,
               paths: Callable[[int], tuple[Path | None, Path | None]] | None = None,
               names: Sequence[str | None] | None = None, resume: bool = False,
               logfile: str | Path | None = None, progress: bool | None = None,
               handle_signals: bool = True,
               meta: dict[str, Any] | Callable[[int], dict[str, Any]] | None = None,
               before: Callable[[Any, int], Any] | None = None,
               on_stage: Callable[[Any, dict[str, Any]], None] | None = None) -> StagedRun:
    """Relax ``atoms`` stage after stage, each from where the last ended.

    Parameters
    ----------
    atoms : ase.Atoms
        The sheet (LeafCalculator attached); left at the last stage's state.
    stages : RunConfig or sequence of RelaxSettings
        A config (its [relax] from its start, then each [[stage]];
        :meth:`~aseleaf.config.RunConfig.stage_settings`), or the settings of
        each stage (a later stage starts from the current shape whatever its
        ``initial``).
    folder, paths
        Where stage k writes: ``paths(k)`` gives (trajectory, checkpoint), either
        None for none; default :func:`stage_paths` in ``folder`` (which must exist).
    names
        A name for each stage's record (a config's: its [[stage]] names).
    resume : bool
        Continue each stage whose checkpoint exists.
    logfile, progress, handle_signals
        As :func:`aseleaf.relax`; a stage stopped by SIGINT/SIGTERM ends the run
        (``StagedRun.interrupted``), and no later stage runs.
    meta : dict or callable, optional
        What stage k's checkpoint must match to be resumed: ``meta(k)``, or the dict
        for stage 0 and the dict with ``stage = k`` after it (default for a config:
        the config without relax.steps).
    before : callable, optional
        ``before(atoms, k)`` before stage k ≥ 1 runs, e.g. to change the metric.
    on_stage : callable, optional
        ``on_stage(atoms, record)`` after each stage, e.g. to add measures to its record.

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
    from .errors import InputError, RelaxDiverged
    from .relax import relax

    if isinstance(stages, RunConfig):
        config = stages
        settings = [config.stage_settings(k) for k in range(1 + len(config.stages))]
        names = names or [None, *(st.get("name") for st in config.stages)]
        meta = meta if meta is not None else {"config": without_steps(config.todict())}
    else:
        settings = list(stages)
    if not settings or not all(isinstance(s, RelaxSettings) for s in settings):
        raise InputError(f"stages must be a RunConfig or RelaxSettings, got {stages!r}")
    if paths is None:
        if folder is None:
            raise InputError("run_stages needs a folder or paths for the stages' files")
        paths = lambda k: stage_paths(folder, k)  # noqa: E731
    names = list(names) if names is not None else [None] * len(settings)

    def meta_of(k: int) -> dict[str, Any] | None:
        if callable(meta):
            return meta(k)
        return meta if meta is None or k == 0 else {**meta, "stage": k}

    records: list[dict[str, Any]] = []
    results, frames, total = [], [], 0
    for k, st in enumerate(settings):
        if k and before is not None:
            before(atoms, k)
        traj, ckpt = paths(k)
        if k:
            st = st.replace(initial="current")
        try:
            result = relax(atoms, settings=st, trajectory=traj, logfile=logfile,
                           progress=progress, checkpoint=ckpt,
                           resume=bool(resume and ckpt is not None and Path(ckpt).exists()),
                           handle_signals=handle_signals, meta=meta_of(k))
        except RelaxDiverged as exc:
            exc.stage, exc.stages = k, records
            raise
        frames.append((traj, total))
        total += result.steps
        rec = {"stage": k, "name": names[k], "target_fmax": st.fmax,
               **result.todict(), "stage_steps": result.steps, "steps": total}
        if on_stage is not None:
            on_stage(atoms, rec)
        records.append(rec)
        results.append(result)
        if result.interrupted:
            break
    return StagedRun(stages=records, results=results, frames=frames)
