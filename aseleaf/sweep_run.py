"""Running a sweep's points on Dask (``aseleaf sweep``), each into its row of ase.db.

:func:`run_sweep` skips the points already done in the database, sends the
rest to a ``dask.distributed`` cluster — a :class:`~distributed.LocalCluster`
of N worker processes, one thread each with Numba and BLAS held to one
thread, or an existing cluster at ``--scheduler`` — and writes each result as
it arrives, from the client alone, one transaction a row. A killed client
loses only the points in flight; running the sweep again finishes the rest.
On a worker, :func:`run_point` relaxes one config with
:func:`aseleaf.relax.relax` and measures it; a run that raises comes back as
a "failed" result with its error, and the sweep goes on.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import sweep_db
from .config import RunConfig
from .sweep import Sweep

__all__ = ["run_point", "worker_threads", "measures", "run_sweep", "SweepReport", "WORKER_ENV",
           "local_cluster"]

#: the environment of a local cluster's worker processes: one thread for Numba and BLAS
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "MKL_NUM_THREADS": "1"}
#: how long to wait for the scheduler at --scheduler
SCHEDULER_TIMEOUT = "10s"


def _one_thread() -> None:
    """Numba to one thread in this worker, whatever environment it was started with."""
    import numba

    numba.set_num_threads(1)


def worker_threads() -> dict[str, Any]:
    """What a worker runs with: its thread variables, Numba's threads, each BLAS pool's."""
    import numba
    from threadpoolctl import threadpool_info

    return {"env": {k: os.environ.get(k) for k in WORKER_ENV},
            "numba": numba.get_num_threads(),
            "blas": [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]}


def run_point(config: RunConfig) -> dict[str, Any]:
    """Relax one point's config and measure it: a dict for :func:`aseleaf.sweep_db.write_result`.

    [relax] first, then each [[stage]] of the config from where the last ended;
    ``energy``, ``fmax``, ``converged`` and the measures are the final state's,
    ``steps`` the sum over the stages, and with stages, ``stages`` one record a
    stage (a named one with the measures at its end). Never raises for a failed
    run: ``status`` is then "failed" and ``error`` the exception's type,
    message and last frame.
    """
    from .errors import RelaxDiverged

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
    from .relax import relax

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
        from . import flower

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

    from . import flower
    from .flower.buckle import first_onset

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


@dataclass
class SweepReport:
    """How a sweep went: points in all, skipped as already done, done and failed now."""

    total: int
    skipped: int
    done: int = 0
    failed: int = 0
    errors: list[str] = field(default_factory=list)
    wall_s: float = 0.0


def local_cluster(workers: int | None):
    """A LocalCluster of ``workers`` processes (default: the cores), one thread each."""
    import logging

    import dask
    from distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    environ = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **WORKER_ENV}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                            dashboard_address=":0", silence_logs=logging.ERROR,
                            env=dict(WORKER_ENV))


def _client(workers: int | None, scheduler: str | None):
    from distributed import Client

    from .errors import InputError

    if scheduler is None:
        cluster = local_cluster(workers)
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT), None
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"cannot reach the Dask scheduler at --scheduler {scheduler!r}: "
                         f"{exc}; start one with `dask scheduler` and workers with "
                         "`dask worker ADDRESS --nthreads 1`") from None


def run_sweep(sweep: Sweep, target: str, workers: int | None = None,
              scheduler: str | None = None, progress: bool | None = None) -> SweepReport:
    """Run every point of ``sweep`` not yet done in TARGET; see the module docstring."""
    db = sweep_db.connect(target)
    done = sweep_db.done_points(db)
    todo = {}
    for p in sweep.points:  # one run per distinct config
        if p.hash not in done:
            todo.setdefault(p.hash, p)
    report = SweepReport(total=len(sweep.points), skipped=len(sweep.points) - len(todo))
    t0 = time.perf_counter()
    if todo:
        client, cluster = _client(workers, scheduler)
        try:
            _gather(client, db, sweep, list(todo.values()), report, progress)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    report.wall_s = time.perf_counter() - t0
    return report


def _gather(client, db, sweep: Sweep, todo: list, report: SweepReport,
            progress: bool | None) -> None:
    """Submit ``todo`` and write each result as it completes, with a progress bar."""
    from distributed import as_completed

    futures = {client.submit(run_point, p.config, key=f"aseleaf-point-{p.hash}", pure=False): p
               for p in todo}
    bar = _Bar(report, client, progress, pending=len(futures))
    try:
        for fut in as_completed(futures):
            p = futures.pop(fut)
            try:
                result = fut.result()
            except Exception as exc:  # the task itself was lost, e.g. KilledWorker
                result = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
            sweep_db.write_result(db, sweep, p, result)
            if result["status"] == "done":
                report.done += 1
            else:
                report.failed += 1
                report.errors.append(f"point {p.index + 1} ({p.label()}): {result['error']}")
            bar.update(p, result, pending=len(futures))
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        bar.close()


class _Bar:
    """tqdm over points on a terminal (done, failed, running); a line a point otherwise."""

    def __init__(self, report: SweepReport, client, enabled: bool | None, pending: int):
        self.report, self.enabled = report, enabled is not False
        self.threads = max(1, sum(client.nthreads().values()))
        self.bar = None
        if enabled is True or (enabled is None and sys.stderr.isatty()):
            from tqdm.auto import tqdm

            self.bar = tqdm(total=report.total, initial=report.skipped, unit="point",
                            desc="sweep", dynamic_ncols=True)
            self.bar.set_postfix(done=0, failed=0, running=min(pending, self.threads))

    def update(self, point, result: dict[str, Any], pending: int) -> None:
        r = self.report
        running = min(pending, self.threads)
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(done=r.done, failed=r.failed, running=running)
        elif self.enabled:
            what = (f"E {result['energy']:.6g}, {result['steps']} steps"
                    if result["status"] == "done" else result["error"])
            print(f"sweep: {r.skipped + r.done + r.failed}/{r.total} point {point.index + 1} "
                  f"({point.label()}) {result['status']}: {what}; running {running}",
                  file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
