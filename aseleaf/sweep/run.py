"""Running a sweep's points on Dask (``aseleaf sweep``), each into its row of ase.db.

:func:`run_sweep` skips the points already done in the database, sends the
rest to a ``dask.distributed`` cluster — a :class:`~distributed.LocalCluster`
of N worker processes, one thread each with Numba and BLAS held to one
thread, or an existing cluster at ``--scheduler`` — and writes each result as
it arrives, from the client alone, one transaction a row. A killed client
loses nothing: each point in flight checkpoints into its own folder
(:func:`checkpoint_folder`), and running the sweep again resumes those points
from their checkpoints and runs the rest.
On a worker, :func:`aseleaf.sweep.point.run_point` relaxes one config and
measures it; a run that raises comes back as a "failed" result with its
error, and the sweep goes on.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import db as sweep_db
from .point import run_point
from .spec import Sweep

__all__ = ["worker_threads", "run_sweep", "SweepReport", "WORKER_ENV", "local_cluster",
           "checkpoint_folder", "remeasure"]

#: the environment of a local cluster's worker processes: one thread for Numba and BLAS
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "MKL_NUM_THREADS": "1"}
#: how long to wait for the scheduler at --scheduler
SCHEDULER_TIMEOUT = "10s"


def worker_threads() -> dict[str, Any]:
    """What a worker runs with: its thread variables, Numba's threads, each BLAS pool's.

    Returns
    -------
    dict
        ``env`` (each variable of :data:`WORKER_ENV` to its value here, or None),
        ``numba`` (Numba's thread count) and ``blas`` (the thread count of each BLAS
        pool loaded, a list of int).
    """
    import numba
    from threadpoolctl import threadpool_info

    return {"env": {k: os.environ.get(k) for k in WORKER_ENV},
            "numba": numba.get_num_threads(),
            "blas": [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]}


@dataclass
class SweepReport:
    """How a sweep went: points in all, skipped as already done, done and failed now.

    Parameters
    ----------
    total : int
        The sweep's points.
    skipped : int
        Points already done in the database (or repeating the config of another point).
    done, failed : int, optional
        Points finished and failed in this run.
    errors : list of str, optional
        The errors of the failed points.
    wall_s : float, optional
        The run's wall time, in s.
    """

    total: int
    skipped: int
    done: int = 0
    failed: int = 0
    errors: list[str] = field(default_factory=list)
    wall_s: float = 0.0


def local_cluster(workers: int | None):
    """A LocalCluster of ``workers`` processes (default: the cores), one thread each.

    Parameters
    ----------
    workers : int or None
        The number of worker processes; None (or 0): ``os.cpu_count()``.

    Returns
    -------
    distributed.LocalCluster
        The cluster, its workers started with :data:`WORKER_ENV` (one thread for Numba
        and BLAS) and no dashboard port fixed; the caller closes it.
    """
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

    from ..errors import InputError

    if scheduler is None:
        cluster = local_cluster(workers)
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT), None
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"cannot reach the Dask scheduler at --scheduler {scheduler!r}: "
                         f"{exc}; start one with `dask scheduler` and workers with "
                         "`dask worker ADDRESS --nthreads 1`") from None


def checkpoint_folder(target: str, scheduler: str | None = None) -> Path | None:
    """Where the points in flight keep their checkpoints by default: next to a SQLite
    TARGET, ``results.db`` -> ``results.points/``; none for PostgreSQL or a --scheduler
    (whose workers may not see this machine's files).

    Parameters
    ----------
    target : str
        The ``--db`` target: a SQLite path or a PostgreSQL URL.
    scheduler : str or None, optional
        The ``--scheduler`` address, if the points run on a remote Dask scheduler.

    Returns
    -------
    pathlib.Path or None
        The folder (not created here), or None.

    Examples
    --------
    >>> from aseleaf.sweep.run import checkpoint_folder
    >>> checkpoint_folder("out/results.db").as_posix()
    'out/results.points'
    >>> checkpoint_folder("out/results.db", scheduler="tcp://host:8786") is None
    True
    """
    if scheduler is not None or sweep_db.is_postgres(str(target)):
        return None
    return Path(target).with_suffix(".points")


def require_dask() -> None:
    """An :class:`InputError` naming the extra to install when Dask is missing."""
    import importlib.util

    from ..errors import InputError

    if importlib.util.find_spec("distributed") is None:
        raise InputError("aseleaf sweep runs its points on Dask: pip install 'aseleaf[sweep]' "
                         "(dask[distributed])")


def run_sweep(sweep: Sweep, target: str, workers: int | None = None,
              scheduler: str | None = None, progress: bool | None = None,
              checkpoints: str | Path | None | bool = True) -> SweepReport:
    """Run every point of ``sweep`` not yet done in TARGET; see the module docstring.

    Parameters
    ----------
    sweep : Sweep
        The validated sweep; points with the same config run once.
    target : str
        The ``--db`` target (:func:`aseleaf.sweep.db.connect`).
    workers : int or None, optional
        Worker processes of the local cluster (default: the cores); unused with
        ``scheduler``.
    scheduler : str or None, optional
        Address of a running Dask scheduler to use instead of a local cluster.
    progress : bool or None, optional
        Show a progress bar on standard error; None: when it is a terminal.
    checkpoints : bool or str or pathlib.Path or None, optional
        True for :func:`checkpoint_folder`, a folder, or False/None for none. Each
        point in flight checkpoints into its own sub-folder (its hash), so a stopped
        sweep resumes those points where they were; the sub-folder is removed once the
        point's row is written.

    Returns
    -------
    SweepReport
        How the sweep went.

    Raises
    ------
    InputError
        If Dask is not installed, the database cannot be opened, or the scheduler
        cannot be reached.
    """
    require_dask()
    folder = (checkpoint_folder(target, scheduler) if checkpoints is True
              else Path(checkpoints) if checkpoints else None)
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
            _gather(client, db, sweep, list(todo.values()), report, progress, folder)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    if folder is not None and folder.is_dir() and not any(folder.iterdir()):
        folder.rmdir()
    report.wall_s = time.perf_counter() - t0
    return report


def remeasure(sweep: Sweep, target: str, progress: bool | None = None) -> int:
    """Measure again, from its stored state, every done row of ``sweep`` in TARGET.

    For rows written before a measure changed (:func:`aseleaf.sweep.point.measures`):
    the measures of the final state are recomputed with the current code and replace
    the row's; those it cannot recompute from the state alone (``lambda_min`` and
    ``minimum``, the trajectory-based onset of a cylinder) keep their values. The
    rows' states, energies and stages are left alone.

    Parameters
    ----------
    sweep : Sweep
        The validated sweep whose points' rows are remeasured.
    target : str
        The ``--db`` target; a SQLite file must exist.
    progress : bool or None, optional
        Print a line to standard error after each row.

    Returns
    -------
    int
        The rows updated.

    Raises
    ------
    InputError
        If the database cannot be opened.
    """
    from ..loading import load
    from .point import measures

    db = sweep_db.connect(target, must_exist=True)
    n = 0
    for p in sweep.points:
        row = next(iter(db.select(point=p.hash, status="done")), None)
        if row is None:
            continue
        atoms = load(f"{target}@id={row.id}")
        sweep_db.update_measures(db, row.id, {**row.data.get("measures", {}), **measures(atoms)})
        n += 1
        if progress:
            print(f"remeasure: {n} rows ({p.label()})", file=sys.stderr, flush=True)
    return n


def _gather(client, db, sweep: Sweep, todo: list, report: SweepReport,
            progress: bool | None, folder: Path | None) -> None:
    """Submit ``todo`` and write each result as it completes, with a progress bar."""
    import shutil

    from distributed import as_completed

    def where(p):
        return None if folder is None else str(folder.resolve() / p.hash)

    futures = {client.submit(run_point, p.config, sweep.stability, where(p),
                             key=f"aseleaf-point-{p.hash}", pure=False): p for p in todo}
    bar = _Bar(report, client, progress, pending=len(futures))
    try:
        for fut in as_completed(futures):
            p = futures.pop(fut)
            try:
                result = fut.result()
            except Exception as exc:  # the task itself was lost, e.g. KilledWorker
                result = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
            sweep_db.write_result(db, sweep, p, result)
            if folder is not None:
                shutil.rmtree(folder / p.hash, ignore_errors=True)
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
