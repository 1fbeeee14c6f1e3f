"""Relaxing a flower through its buckling (Sec. II, Fig. `trumpet`), its rim watched stage by stage.

A cylinder beyond the Gauss–Bonnet bound (Eq. `G-B6`) relaxes through an
instability: the rim first chooses a number of waves, which then coarsen.
:func:`buckle` records :func:`aseleaf.flower.rim.rim_measures` along the way.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ase import Atoms

from ..calculator import fmax
from ..errors import InputError
from .cylinder_grid import cylinder_sheet
from .rim import rim_measures

__all__ = ["STAGES", "ONSET_AMPLITUDE", "Buckling", "buckle", "first_onset"]

#: a rim amplitude (units of a) from which a frame counts as the onset of ripples
ONSET_AMPLITUDE = 0.3


def first_onset(rows: Iterable[dict[str, Any]], a: float = 1.0,
                amplitude: float = ONSET_AMPLITUDE) -> dict[str, Any] | None:
    """The first of ``rows`` (each with ``ripples`` and ``amplitude``, the rim's of one
    frame) whose rim has ripples and an amplitude of at least ``amplitude`` a; None if
    none does. Read lazily: rows after it are not computed."""
    return next((h for h in rows if h["ripples"] > 0 and h["amplitude"] >= amplitude * a),
                None)


#: the keys of :func:`~aseleaf.flower.rim.rim_measures` a stage's record carries
_RIM_KEYS = ("ripples", "dominant_mode", "amplitude", "rim_radius", "height_ptp")

#: FIRE from the started cylinder to fmax 1e-3 (capped), LBFGS to finish the same fmax, then
#: LBFGS to 1e-4: the "deep" stage, along which a strongly buckled rim keeps coarsening.
STAGES = (("FIRE", 1e-3, 40_000), ("LBFGS", 1e-3, 20_000), ("LBFGS", 1e-4, 20_000))


@dataclass
class Buckling:
    """How a cylinder relaxed (:func:`buckle`): its stages, the onset of ripples, a history.

    ``stages`` holds each stage's :class:`~aseleaf.relax.RelaxResult` fields
    plus the rim at its end (:func:`~aseleaf.flower.rim.rim_measures`: ripples,
    dominant_mode, amplitude, rim_radius, height_ptp). ``history`` has one row
    per recorded frame: step (counted over all stages), stage index, optimizer,
    energy, fmax, ripples, amplitude (max |rim signal|, units of a), rim_radius.
    ``onset_step`` is the first recorded step with ripples and an amplitude of
    at least ``onset_amplitude`` (None if never), ``onset_ripples`` the count
    there: the waves the instability chose before they coarsen.
    """

    stages: list[dict[str, Any]]
    history: list[dict[str, Any]]
    onset_step: int | None
    onset_ripples: int
    wall_s: float

    @property
    def steps(self) -> int:
        return sum(s["steps"] for s in self.stages)

    def todict(self) -> dict[str, Any]:
        return {"stages": self.stages, "history": self.history, "onset_step": self.onset_step,
                "onset_ripples": self.onset_ripples, "wall_s": self.wall_s,
                "steps": self.steps}


def _stage_history(path: Path, scratch: Atoms, k: int, name: str, offset: int
                   ) -> list[dict[str, Any]]:
    """One row per frame of stage k's trajectory (a later stage's first frame skipped)."""
    from ase.io import read

    rows = []
    for frame in read(path, ":")[(1 if k else 0):]:
        scratch.positions = frame.positions
        row = rim_measures(scratch)
        rows.append({"step": offset + int(frame.info["step"]), "stage": k, "optimizer": name,
                     "energy": float(frame.get_potential_energy()),
                     "fmax": fmax(frame.get_forces()), "ripples": row["ripples"],
                     "amplitude": row["amplitude"], "rim_radius": row["rim_radius"]})
    return rows


def buckle(atoms: Atoms, stages: Sequence[tuple[str, float, int]] = STAGES,
           trajectories: Sequence[str | Path] | None = None, every: int = 100,
           onset_amplitude: float = ONSET_AMPLITUDE,
           checkpoint_dir: str | Path | None = None) -> Buckling:
    """Relax a cylinder stage by stage and watch its rim (default :data:`STAGES`).

    ``stages`` is a sequence of (optimizer, fmax, steps); each starts where
    the last ended. Every ``every`` steps a frame is written and its rim
    measured; ``trajectories`` (one path per stage, or None for files in
    ``checkpoint_dir`` or a scratch folder) keeps them, each loadable by
    :func:`aseleaf.load`. With ``checkpoint_dir`` each stage is checkpointed
    there (``stageK.npz``) and a second call resumes: finished stages return
    at once, the one that was stopped continues step for step. ``atoms`` is
    left at the end of the last stage.
    """
    import tempfile

    from ..settings import RelaxSettings
    from ..stages import run_stages

    sheet, _ = cylinder_sheet(atoms)
    stages = [tuple(st) for st in stages]
    if not stages or any(len(st) != 3 for st in stages):
        raise InputError(f"stages must be (optimizer, fmax, steps) triples, got {stages!r}")
    if trajectories is not None and len(trajectories) != len(stages):
        raise InputError(f"give one trajectory per stage ({len(stages)}), got "
                         f"{len(trajectories)}")
    settings = [RelaxSettings(optimizer=name, fmax=f, steps=n, traj_interval=every)
                for name, f, n in stages]
    with tempfile.TemporaryDirectory(prefix="aseleaf-buckle-") as tmp:
        folder = Path(checkpoint_dir or tmp)
        folder.mkdir(parents=True, exist_ok=True)

        def paths(k):
            traj = folder / f"stage{k}.traj" if trajectories is None else Path(trajectories[k])
            return traj, folder / f"stage{k}.npz" if checkpoint_dir is not None else None

        run = run_stages(atoms, settings, paths=paths, resume=True, progress=False,
                         meta=lambda k: {"buckle_stage": k, "stages": stages},
                         on_stage=lambda at, rec: rec.update(rim_measures(at)))
        if run.interrupted:  # SIGINT/SIGTERM: do not go on to the next stage
            raise KeyboardInterrupt(f"stopped in stage {len(run.stages) - 1} "
                                    f"({stages[len(run.stages) - 1][0]}) at step "
                                    f"{run.result.steps}")
        scratch = atoms.copy()
        scratch.calc = atoms.calc
        history = []
        for k, (traj, first) in enumerate(run.frames):
            history += _stage_history(traj, scratch, k, stages[k][0], first)
    done = [{**r.todict(), **{key: rec[key] for key in rec if key in _RIM_KEYS}}
            for r, rec in zip(run.results, run.stages, strict=True)]
    wall = sum(r.wall_s_total for r in run.results)
    a = sheet.get("a", 1.0)
    onset = first_onset(history, a, onset_amplitude)
    return Buckling(stages=done, history=history,
                    onset_step=None if onset is None else onset["step"],
                    onset_ripples=0 if onset is None else onset["ripples"], wall_s=wall)
