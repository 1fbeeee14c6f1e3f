"""``aseleaf sweep``: points, validation, Dask (local and remote), ase.db (SQLite, PostgreSQL),
resume after a killed client, failed points, sweep-plot.

Sheets are 16 × 4 × 2 = 128 atoms relaxed for 40 steps, so a point takes
well under a second once Numba's cache is warm; most of a test's time is the
Dask cluster starting its worker processes.
"""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from scripts import load_script

from aseleaf.cli import main
from aseleaf.errors import InputError
from aseleaf.sweep import expand, load_sweep, parse_sweep, point_hash

BASE = """\
[sheet]
geometry = "strip"
nx = 16
ny = 4
layers = 2
period = 12.0

[metric]
kind = "linear"
sqrt_g0 = 1.0
R = 20.0

[relax]
fmax = 1e-3
steps = {steps}
initial = "flat"
"""
#: 2 × 3 = 6 points; the two with relax.noise = 100 (atoms 100 a from their places) are valid
#: and diverge at step 0 (bonds stretched beyond 10×)
SWEEP = BASE + """
[sweep]
grid = { "metric.R" = [20.0, 30.0] }
zip = { "relax.seed" = [0, 1, 2], "relax.noise" = [1e-3, 1e-3, 100.0] }
"""
BIN = Path(sys.executable).parent


def write(tmp_path: Path, text: str, name: str = "sweep.toml", steps: int = 40) -> Path:
    path = tmp_path / name
    path.write_text(text.replace("{steps}", str(steps)))
    return path


def _rows(target: str):
    from ase.db import connect

    return list(connect(target).select())


# --- points ---------------------------------------------------------------------------------

def test_grid_times_zip_in_order():
    pts = expand({"sheet.x": [1, 2], "sheet.y": [3, 4]}, {"relax.u": [5, 6], "relax.v": [7, 8]})
    assert len(pts) == 8
    assert pts[0] == {"sheet.x": 1, "sheet.y": 3, "relax.u": 5, "relax.v": 7}
    assert pts[1] == {"sheet.x": 1, "sheet.y": 3, "relax.u": 6, "relax.v": 8}
    assert pts[-1] == {"sheet.x": 2, "sheet.y": 4, "relax.u": 6, "relax.v": 8}


@pytest.mark.parametrize("sweep, words", [
    ({"grid": {"R": [1.0]}}, ["'R'", "dotted", "metric.R"]),
    ({"grid": {"sheets.nx": [10]}}, ["'sheets.nx'", "sheet, metric, relax, start"]),
    ({"zip": {"metric.R": [20.0], "relax.seed": [0, 1]}}, ["equal lengths", "metric.R: 1"]),
    ({"grid": {"metric.R": []}}, ["non-empty list"]),
    ({"grid": {"metric.R": [20.0]}, "zip": {"metric.R": [30.0]}}, ["both"]),
    ({"gird": {"metric.R": [20.0]}}, ["sweep.gird", "grid, zip"]),
    ({}, ["sweeps nothing"]),
])
def test_bad_sweep_tables(sweep, words):
    from aseleaf.config import tomllib

    data = tomllib.loads(BASE.replace("{steps}", "40"))
    with pytest.raises(InputError) as err:
        parse_sweep({**data, "sweep": sweep})
    assert "\n" not in str(err.value)
    for w in words:
        assert w in str(err.value)


@pytest.mark.parametrize("grid, words", [
    ('"relax.fmax" = [1e-3, -1.0]', ["point 2 of 2", "relax.fmax = -1.0", "positive"]),
    ('"relax.bogus" = [1]', ["point 1 of 1", "relax.bogus", "valid keys are"]),
    ('"sheet.nx" = [16, 2.5]', ["point 2 of 2", "sheet.nx = 2.5", "integer"]),
    ('"metric.kind" = ["linear", "wobbly"]', ["point 2 of 2", "wobbly"]),
])
def test_a_bad_point_stops_before_any_work(tmp_path, capsys, grid, words):
    path = write(tmp_path, BASE + f"\n[sweep]\ngrid = {{ {grid} }}\n")
    db = tmp_path / "results.db"
    assert main(["sweep", str(path), "--db", str(db)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for w in words:
        assert w in err
    assert not db.exists()


def test_every_bad_point_is_named_before_any_work(tmp_path, capsys):
    """The checks of ``aseleaf relax`` for every point, all listed at once: √g_xx ≤ 0 on the
    sheet (R = 1.5: √g_xx = 1 − y/R < 0 at y = 1.59), a missing, a truncated and a foreign
    trajectory, a trajectory of another sheet; exit 2, no database, no folder."""
    from ase.build import bulk
    from ase.calculators.emt import EMT
    from ase.io import write as ase_write

    import aseleaf

    other = aseleaf.strip(8, 4, "1", period=8.0)
    ase_write(tmp_path / "other.traj", other)
    (tmp_path / "trunc.traj").write_bytes((tmp_path / "other.traj").read_bytes()[:300])
    cu = bulk("Cu")
    cu.calc = EMT()
    cu.get_potential_energy()
    ase_write(tmp_path / "emt.traj", cu)
    initials = '["flat", "nope.traj", "trunc.traj", "emt.traj", "other.traj"]'
    path = write(tmp_path, BASE + f'\n[sweep]\ngrid = {{ "metric.R" = [20.0, 1.5] }}\n'
                 f'zip = {{ "relax.initial" = {initials} }}\n')
    before = set(tmp_path.iterdir())
    db = tmp_path / "results.db"
    assert main(["sweep", str(path), "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("aseleaf: error: 9 of 10 points are invalid:\n")
    for words in (["point 2 of 10", "'nope.traj'", "no such trajectory file"],
                  ["point 3 of 10", "'trunc.traj'", "not a readable ASE trajectory"],
                  ["point 4 of 10", "'emt.traj'", "was not written by aseleaf"],
                  ["point 5 of 10", "'other.traj' holds 64 atoms; this sheet has 128"],
                  ["point 6 of 10 (metric.R = 1.5, relax.initial = 'flat')", "√g_xx = -0.05847",
                   "must be finite and positive"]):
        line = next(ln for ln in err.splitlines() if words[0] in ln)
        assert all(w in line for w in words), line
    assert set(tmp_path.iterdir()) == before


def test_a_point_too_large_for_memory_is_refused_before_its_sheet_is_built(tmp_path, capsys,
                                                                           monkeypatch):
    """The memory estimate comes before the metric check, which would allocate the sheet's
    rows; --force skips it (and the sweep then runs)."""
    import aseleaf.lattice
    import aseleaf.memory

    built = []
    monkeypatch.setattr(aseleaf.memory, "available", lambda: 16 * 2**30)
    monkeypatch.setattr(aseleaf.lattice, "build_lattice",
                        lambda spec, metric: built.append(spec.nx) or [])
    path = write(tmp_path, BASE + '\n[sweep]\nzip = { "sheet.nx" = [16, 20000], "sheet.ny" = '
                 '[4, 2000], "sheet.period" = [12.0, 20000.0] }\n')
    db = tmp_path / "results.db"
    assert main(["sweep", str(path), "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("aseleaf: error: point 2 of 2 (sheet.nx = 20000, sheet.ny = 2000")
    assert "80,000,000 atoms needs about 45.0 GiB" in err and "16.0 GiB is available" in err
    assert built == [16] and not db.exists()
    assert [p.config.sheet["nx"] for p in load_sweep(path, force=True).points] == [16, 20000]


def test_point_hash_is_the_full_config(tmp_path):
    a = load_sweep(write(tmp_path, SWEEP, "a.toml"))
    # the same runs, with a default spelled out and the keys in another order
    from aseleaf.config import DEFAULTS

    default = DEFAULTS["relax"]["optimizer"]
    spelled = SWEEP.replace('initial = "flat"\n', f'initial = "flat"\noptimizer = "{default}"\n')
    b = load_sweep(write(tmp_path, spelled, "b.toml"))
    assert [p.hash for p in a.points] == [p.hash for p in b.points]
    assert len({p.hash for p in a.points}) == 6
    assert a.points[0].hash == point_hash(a.points[0].config.todict())
    assert a.name == "a" and a.keys == ("metric.R", "relax.seed", "relax.noise")


# --- running --------------------------------------------------------------------------------

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pg_bindir() -> Path:
    try:
        named = subprocess.run(["pg_config", "--bindir"], capture_output=True, text=True,
                               check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        named = ""
    for d in [named, *sorted(glob.glob("/usr/lib/postgresql/*/bin"), reverse=True)]:
        if d and (Path(d) / "initdb").is_file() and (Path(d) / "pg_ctl").is_file():
            return Path(d)
    pytest.fail("the PostgreSQL server (initdb, pg_ctl) is not installed: `pg_config --bindir` "
                f"names {named or 'nothing'} and /usr/lib/postgresql/*/bin holds none; install "
                "Debian's postgresql package (apt-get install postgresql), as .ci/run does")


@pytest.fixture(scope="module")
def postgres():
    """A PostgreSQL server of its own on a free port of 127.0.0.1, trust auth; its URL."""
    bindir = _pg_bindir()
    root = Path(tempfile.mkdtemp(prefix="aseleaf-pg-"))
    as_pg = []
    if os.geteuid() == 0:  # initdb refuses root: run the server as the postgres user
        shutil.chown(root, "postgres", "postgres")
        as_pg = ["runuser", "-u", "postgres", "--"]
    port, data = _free_port(), root / "data"
    run = dict(check=True, capture_output=True, text=True)
    subprocess.run([*as_pg, bindir / "initdb", "-D", data, "-A", "trust", "-U", "postgres",
                    "-N"], **run)
    subprocess.run([*as_pg, bindir / "pg_ctl", "-D", data, "-l", root / "server.log", "-w",
                    "-o", f"-p {port} -k {root} -c listen_addresses=127.0.0.1 -c fsync=off",
                    "start"], **run)
    try:
        subprocess.run([*as_pg, bindir / "createdb", "-h", "127.0.0.1", "-p", str(port), "-U",
                        "postgres", "aseleaf"], **run)
        yield f"postgresql://postgres@127.0.0.1:{port}/aseleaf"
    finally:
        subprocess.run([*as_pg, bindir / "pg_ctl", "-D", data, "-m", "immediate", "stop"],
                       capture_output=True)
        shutil.rmtree(root, ignore_errors=True)


@pytest.fixture(scope="module")
def local2():
    """One LocalCluster of 2 workers (the one ``aseleaf sweep --workers 2`` makes) for the
    tests that need a cluster but not their own; its scheduler's address."""
    from aseleaf.sweep.run import local_cluster

    with local_cluster(2) as cluster:
        yield cluster.scheduler_address


@pytest.fixture(params=["sqlite", "postgresql"])
def target(request, tmp_path):
    if request.param == "sqlite":
        return str(tmp_path / "results.db")
    return request.getfixturevalue("postgres")


@pytest.mark.slow  # 8 s of Dask start-up; the fast subset keeps the sweep's unit tests
def test_sweep_on_a_local_cluster_of_two(tmp_path, target, capsys, is_picture, local2):
    """SQLite: ``--workers 2`` starts its own cluster; PostgreSQL: the same cluster, shared."""
    path = write(tmp_path, SWEEP)
    cluster = (["--workers", "2"] if target.endswith(".db") else ["--scheduler", local2])
    assert main(["sweep", str(path), "--db", target, *cluster, "--quiet"]) == 3
    out, err = capsys.readouterr()
    assert "6 points, 0 already done, 4 done now, 2 failed" in out
    assert err.count("aseleaf: failed: point") == 2 and "is stretched" in err
    rows = _rows(target)
    assert len(rows) == 6 and len({r.point for r in rows}) == 6
    assert {r.point for r in rows} == {p.hash for p in load_sweep(path).points}
    done = [r for r in rows if r.status == "done"]
    failed = [r for r in rows if r.status == "failed"]
    assert len(done) == 4 and len(failed) == 2
    for r in done:
        assert r.natoms == 128 and r.energy > 0 and r.fmax > 0 and r.steps == 40
        assert r.converged is False and r.wall_s > 0 and r.period == 12.0
        assert r.sweep == "sweep" and r.metric_R in (20.0, 30.0) and r.relax_seed in (0, 1)
        assert r.data["config"]["metric"]["R"] == r.metric_R
        assert r.data["config"]["relax"]["seed"] == r.relax_seed
    assert {(r.metric_R, r.relax_seed) for r in done} == {(20.0, 0), (20.0, 1), (30.0, 0),
                                                          (30.0, 1)}
    assert all("diverged" in r.error and r.relax_noise == 100.0 for r in failed)
    ids = {r.point: r.id for r in done}

    # again: the done points are skipped, the failed ones retried (and fail again), one row each
    assert main(["sweep", str(path), "--db", target, "--scheduler", local2, "--quiet"]) == 3
    assert "4 already done, 0 done now, 2 failed" in capsys.readouterr().out
    rows = _rows(target)
    assert len(rows) == 6 and len({r.point for r in rows}) == 6
    assert {r.point: r.id for r in rows if r.status == "done"} == ids

    listing = subprocess.run([BIN / "ase", "db", target, "-c", "id,point,status,metric_R"],
                             capture_output=True, text=True, check=True).stdout
    assert "Rows: 6" in listing and listing.count("done") == 4
    png = tmp_path / "energy.png"
    assert main(["sweep-plot", target, "--x", "metric_R", "--y", "energy", "--by",
                 "relax_seed", "--out", str(png)]) == 0
    table = capsys.readouterr().out
    assert "relax_seed=0  metric_R=20  energy" in table and "n=1" in table
    assert is_picture(png)


def test_local_workers_run_one_numba_and_one_blas_thread(local2):
    from distributed import Client

    from aseleaf.sweep.run import WORKER_ENV, worker_threads

    with Client(local2) as client:
        assert list(client.nthreads().values()) == [1, 1]
        seen = client.run(worker_threads)
    assert len(seen) == 2
    for w in seen.values():
        assert w["env"] == WORKER_ENV and w["numba"] == 1 and set(w["blas"]) <= {1}


@contextlib.contextmanager
def _dask_processes(tmp_path: Path, n_workers: int = 1):
    """`dask scheduler` and ``n_workers`` `dask worker` processes (one thread each, Numba and
    BLAS single-threaded, each in a session of its own); (address, worker processes)."""
    sched_file = tmp_path / "scheduler.json"
    logs = [open(tmp_path / f"{n}.log", "w")  # noqa: SIM115
            for n in ("scheduler", *(f"worker{k}" for k in range(n_workers)))]
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    procs = [subprocess.Popen([BIN / "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", sched_file],
                              stdout=logs[0], stderr=subprocess.STDOUT, env=env)]
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        workers = [subprocess.Popen([BIN / "dask", "worker", "--scheduler-file", sched_file,
                                     "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
                                    stdout=log, stderr=subprocess.STDOUT, env=env,
                                    start_new_session=True) for log in logs[1:]]
        procs += workers
        import json

        from distributed import Client

        address = json.loads(sched_file.read_text())["address"]
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(n_workers, timeout=60)
        yield address, workers
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            p.wait(timeout=30)
        for f in logs:
            f.close()


@pytest.fixture
def dask_cluster(tmp_path):
    """`dask scheduler` and one `dask worker`; the scheduler's address."""
    with _dask_processes(tmp_path) as (address, _):
        yield address


def test_sweep_sent_to_a_running_scheduler(tmp_path, dask_cluster, capsys):
    path = write(tmp_path, BASE + '\n[sweep]\nname = "remote"\ngrid = { "metric.R" = [20.0, '
                 '30.0], "relax.seed" = [0, 1] }\n')
    db = tmp_path / "remote.db"
    assert main(["sweep", str(path), "--db", str(db), "--scheduler", dask_cluster,
                 "--quiet"]) == 0
    assert "4 points, 0 already done, 4 done now, 0 failed" in capsys.readouterr().out
    rows = _rows(str(db))
    assert len(rows) == 4 and all(r.status == "done" and r.sweep == "remote" for r in rows)


def test_an_unreachable_scheduler_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("aseleaf.sweep.run.SCHEDULER_TIMEOUT", "2s")
    path = write(tmp_path, BASE + '\n[sweep]\ngrid = { "relax.seed" = [0] }\n')
    code = main(["sweep", str(path), "--db", str(tmp_path / "r.db"), "--scheduler",
                 f"tcp://127.0.0.1:{_free_port()}", "--quiet"])
    assert code == 2
    errors = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("aseleaf: error")]
    assert len(errors) == 1 and "cannot reach the Dask scheduler at --scheduler" in errors[0]


@pytest.mark.parametrize("db, words", [("results.sqlite", "ending in .db"),
                                       ("nowhere/results.db", "no such folder"),
                                       ("postgresql://nobody@127.0.0.1:1/x", "cannot reach")])
def test_bad_targets(tmp_path, capsys, db, words):
    path = write(tmp_path, BASE + '\n[sweep]\ngrid = { "relax.seed" = [0] }\n')
    target = db if db.startswith("postgresql") else str(tmp_path / db)
    assert main(["sweep", str(path), "--db", target]) == 2
    assert words in capsys.readouterr().err


def test_a_lock_file_left_by_a_killed_client_does_not_block_the_next_run(tmp_path):
    """A client SIGKILLed while ase.db held results.db.lock left the file behind, and the
    resumed sweep waited for it forever; aseleaf's SQLite connection uses SQLite's own
    locks (released by the kernel with the process), so the write goes through."""
    import threading

    from ase import Atoms

    from aseleaf.sweep import db as sweep_db

    path = tmp_path / "results.db"
    (tmp_path / "results.db.lock").write_text("")  # as the killed client left it
    db = sweep_db.connect(path)
    done = []

    def write():
        with db:
            done.append(db.write(Atoms("H"), key_value_pairs={"point": "p"}))

    worker = threading.Thread(target=write, daemon=True)
    worker.start()
    worker.join(timeout=30)
    assert not worker.is_alive() and done and len(_rows(str(path))) == 1


@pytest.mark.slow
def test_resume_after_the_client_is_killed(tmp_path, capsys, local2):
    """SIGKILL the client once 2 of 8 points are in; the rerun does the rest, no duplicates."""
    path = write(tmp_path, BASE + '\n[sweep]\ngrid = { "metric.R" = [20.0, 25.0, 30.0, 35.0], '
                 '"relax.seed" = [0, 1] }\n', steps=150)
    db = tmp_path / "results.db"
    client = subprocess.Popen([BIN / "aseleaf", "sweep", path, "--db", db, "--workers", "1"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    t0 = time.perf_counter()
    try:
        while time.perf_counter() - t0 < 120 and client.poll() is None:
            if db.exists() and len(_rows(str(db))) >= 2:
                break
            time.sleep(0.2)
        assert client.poll() is None, "the sweep ended before it could be killed"
        client.send_signal(signal.SIGKILL)
        client.wait()
        t_kill = time.perf_counter() - t0
    finally:
        try:  # the client's orphaned worker processes
            os.killpg(client.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    at_kill = len(_rows(str(db)))
    assert 2 <= at_kill < 8
    assert main(["sweep", str(path), "--db", str(db), "--scheduler", local2, "--quiet"]) == 0
    out = capsys.readouterr().out
    assert f"8 points, {at_kill} already done, {8 - at_kill} done now, 0 failed" in out
    rows = _rows(str(db))
    assert len(rows) == 8 and len({r.point for r in rows}) == 8
    assert all(r.status == "done" for r in rows)
    print(f"\nkill/resume: 8 points; {at_kill} rows when the client was killed at "
          f"{t_kill:.1f} s; the rerun ran {8 - at_kill}; 8 rows, 8 points")


@pytest.mark.slow
def test_a_killed_worker_loses_only_its_point_in_flight(tmp_path):
    """SIGKILL one of two `dask worker` processes once a row is in: the scheduler gives its
    point to the other worker, and the sweep ends with every point done once."""
    path = write(tmp_path, BASE + '\n[sweep]\ngrid = { "metric.R" = [20.0, 25.0, 30.0, 35.0], '
                 '"relax.seed" = [0, 1] }\n', steps=150)
    db = tmp_path / "results.db"
    with _dask_processes(tmp_path, n_workers=2) as (address, workers):
        sweep = subprocess.Popen([BIN / "aseleaf", "sweep", path, "--db", db, "--scheduler",
                                  address, "--quiet"], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < 120 and sweep.poll() is None:
            if db.exists() and len(_rows(str(db))) >= 1:
                break
            time.sleep(0.2)
        assert sweep.poll() is None, "the sweep ended before a worker could be killed"
        os.killpg(workers[0].pid, signal.SIGKILL)  # the worker and its nanny
        at_kill = len(_rows(str(db)))
        out, err = sweep.communicate(timeout=300)
    assert sweep.returncode == 0, err
    assert "8 points, 0 already done, 8 done now, 0 failed" in out
    rows = _rows(str(db))
    assert len(rows) == 8 and len({r.point for r in rows}) == 8
    assert all(r.status == "done" for r in rows)
    print(f"\nworker killed with {at_kill} of 8 rows in; the sweep ended with 8 rows, 8 points")


def test_a_cylinder_point_measures_its_rim():
    """run_point on a 24 × 4 × 2 cylinder at bound 3: ripples, rim, bound and the onset."""
    from aseleaf.config import parse_config
    from aseleaf.sweep.point import run_point

    cfg = parse_config({"sheet": {"geometry": "cylinder", "nx": 24, "ny": 4, "origin": "edge"},
                        "metric": {"kind": "inverse", "k": 0.8},
                        "relax": {"fmax": 1e-3, "steps": 200, "initial": "taper",
                                  "noise": 1e-2, "traj_interval": 10, "optimizer": "FIRE"}})
    r = run_point(cfg)
    assert r["status"] == "done", r.get("error")
    m = r["measures"]
    assert m["bound"] == pytest.approx(24 / (2 * 3.141592653589793) * 0.8)
    assert m["ripples"] > 0 and 0 < m["rim_radius"] < 24 / (2 * 3.141592653589793)
    assert m["onset_ripples"] > 0 and 0 < m["onset_step"] <= r["steps"]
    assert r["atoms"].get_potential_energy() == pytest.approx(r["energy"])


EDGE = {"sheet": {"geometry": "strip", "nx": 32, "ny": 8, "origin": "edge", "period": 32.2},
        "metric": {"kind": "edge", "s": 1.5, "ell": 2.0},
        "relax": {"fmax": 1e-4, "steps": 3000, "initial": "waves"},
        "start": {"modes": [[2, 1.0, 2.0]]}}


def test_an_edge_strip_point_records_its_waves_energy_split_and_stability():
    """run_point(stability=True) on a 32 × 8 × 2 strip with an edge stretched 1.5-fold:
    the waves at its edge, the four parts of its energy, λ_min and no overlaps."""
    from aseleaf.config import parse_config
    from aseleaf.sweep.point import run_point

    r = run_point(parse_config(EDGE), stability=True)
    assert r["status"] == "done", r.get("error")
    m = r["measures"]
    assert r["converged"] and m["edge_mode"] == 2 and m["edge_wavelength"] == pytest.approx(16.1)
    assert m["edge_amplitude"] > 1.0 and m["n_generations"] >= 1 and m["generations"][0] == 2
    split = sum(m[f"E_{k}"] for k in ("stretching", "bending", "remainder", "interlayer"))
    assert split == pytest.approx(r["energy"], rel=1e-10) and m["E_remainder"] == 0.0
    # this small sheet's waves end on a saddle (λ_min = -1.3e-3 K/a): flagged, not hidden
    assert m["lambda_min"] < -2e-6 and m["minimum"] is False and m["overlaps"] == 0
    assert m["thickness"] == pytest.approx((2 / 3) ** 0.5)


def test_a_point_resumes_from_the_checkpoints_in_its_folder(tmp_path):
    """A point stopped after 40 steps (its folder kept) goes on from step 40, step for step:
    the same end as the point run at once; run again, it ends at once."""
    from aseleaf.config import parse_config
    from aseleaf.sweep.point import run_point

    whole = run_point(parse_config(EDGE), folder=tmp_path / "whole")
    short = parse_config({**EDGE, "relax": {**EDGE["relax"], "steps": 40}})
    assert run_point(short, folder=tmp_path / "p")["steps"] == 40
    resumed = run_point(parse_config(EDGE), folder=tmp_path / "p")
    assert resumed["steps"] == whole["steps"] > 40
    assert resumed["energy"] == pytest.approx(whole["energy"], rel=1e-12)
    again = run_point(parse_config(EDGE), folder=tmp_path / "p")
    assert again["steps"] == whole["steps"] and again["energy"] == resumed["energy"]


def test_sweep_stability_must_be_a_bool(tmp_path):
    assert load_sweep(write(tmp_path, BASE + '[sweep]\nstability = true\n'
                                      'grid = { "relax.seed" = [0] }\n')).stability is True
    assert load_sweep(write(tmp_path, SWEEP)).stability is False
    with pytest.raises(InputError, match="sweep.stability = 'yes' should be true or false"):
        load_sweep(write(tmp_path, BASE + '[sweep]\nstability = "yes"\n'
                                          'grid = { "relax.seed" = [0] }\n'))


def test_the_checkpoints_of_a_sqlite_sweep_sit_next_to_its_database(tmp_path):
    from aseleaf.sweep.run import checkpoint_folder

    assert checkpoint_folder(str(tmp_path / "r.db")) == tmp_path / "r.points"
    assert checkpoint_folder("postgresql://u@h:5432/d") is None
    assert checkpoint_folder(str(tmp_path / "r.db"), scheduler="tcp://h:1") is None


# --- stages ---------------------------------------------------------------------------------

STAGED = """\
[sheet]
geometry = "cylinder"
nx = 24
ny = 4
origin = "edge"

[metric]
kind = "inverse"
k = 0.8

[relax]
optimizer = "FIRE"
fmax = 1e-3
steps = 60
initial = "taper"
noise = 1e-2
traj_interval = 10

[[stage]]
name = "shallow"
optimizer = "LBFGS"
steps = 40

[[stage]]
optimizer = "LBFGS"
fmax = 1e-4
steps = 30
traj_interval = 50

[sweep]
grid = { "relax.seed" = [0] }
"""


def test_stages_run_in_order_and_a_named_one_is_recorded(tmp_path):
    """FIRE, then LBFGS ("shallow"), then a deep LBFGS stage, as examples/flower_sweep/ do:
    each from where the last ended; the row is the final state, shallow_* the named one's."""
    from aseleaf.sweep import db as sweep_db
    from aseleaf.sweep.point import run_point

    sw = load_sweep(write(tmp_path, STAGED))
    cfg = sw.points[0].config
    assert [s["optimizer"] for s in cfg.stages] == ["LBFGS", "LBFGS"]
    assert cfg.stages[0] == {"optimizer": "LBFGS", "fmax": 1e-3, "steps": 40, "maxstep": None,
                             "traj_interval": 10, "name": "shallow"}
    r = run_point(cfg)
    assert r["status"] == "done", r.get("error")
    st = r["stages"]
    assert [s["stage"] for s in st] == [0, 1, 2] and [s["name"] for s in st] == [
        None, "shallow", None]
    assert st[0]["stage_steps"] == 60 and not st[0]["converged"]  # FIRE used its budget
    assert st[0]["energy"] > st[1]["energy"] >= st[2]["energy"] == r["energy"]
    assert r["steps"] == st[2]["steps"] == sum(s["stage_steps"] for s in st)
    assert st[1]["measures"]["ripples"] >= 0 and "onset_step" not in st[1]["measures"]
    assert r["fmax"] == st[2]["fmax"] and r["converged"] == st[2]["converged"]
    db = sweep_db.connect(str(tmp_path / "staged.db"))
    sweep_db.write_result(db, sw, sw.points[0], r)
    row = db.get(point=sw.points[0].hash)
    assert row.energy == pytest.approx(r["energy"]) and row.steps == r["steps"]
    assert row.shallow_energy == pytest.approx(st[1]["energy"])
    assert row.shallow_steps == 60 + st[1]["stage_steps"]
    assert row.shallow_ripples == st[1]["measures"]["ripples"] and row.ripples >= 0
    assert len(row.data["stages"]) == 3 and row.data["config"]["stage"][1]["fmax"] == 1e-4


@pytest.mark.parametrize("stage, words", [
    ('optimizer = "LBFSG"', ["stage 1", "unknown optimizer 'LBFSG'"]),
    ('initial = "flat"', ["stage 1", "unknown key initial", "[relax]'s"]),
    ('name = "2deep"', ["stage 1 ('2deep')", "identifier"]),
    ("fmax = -1e-3", ["stage 1", "fmax = -0.001 must be a positive number"]),
])
def test_bad_stages_stop_before_any_work(tmp_path, capsys, stage, words):
    path = write(tmp_path, BASE + f"\n[[stage]]\n{stage}\n\n[sweep]\ngrid = {{ "
                 '"relax.seed" = [0] }\n')
    assert main(["sweep", str(path), "--db", str(tmp_path / "r.db")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for w in words:
        assert w in err


def test_the_example_sweep_files_are_valid():
    """examples/long_strips.toml and examples/flower_sweep/*.toml: every point validates."""
    root = Path(__file__).parents[1] / "examples"
    counts = {p.stem: len(load_sweep(p).points)
              for p in [root / "long_strips.toml", *sorted((root / "flower_sweep").glob("*.toml"))]}
    assert counts == {"long_strips": 6, "R": 15, "k": 27, "layers": 15, "ny": 9, "quick": 6}
    edge = {p.stem: load_sweep(p) for p in sorted((root / "edge_scaling").glob("*.toml"))}
    assert {k: len(v.points) for k, v in edge.items()} == {"edge_box": 24, "edge_ell": 24,
                                                           "edge_s": 34, "edge_t": 48}
    assert all(v.stability for v in edge.values())
    gen = load_script("examples/edge_scaling/make_sweeps.py")  # what it writes today
    for name, sweep in edge.items():
        cols = gen.points(gen.SWEEPS[name])
        assert [p.values for p in sweep.points] == [dict(zip(cols, v, strict=True))
                                                    for v in zip(*cols.values(), strict=True)]
    long = load_sweep(root / "long_strips.toml")
    assert {p.config.relax["initial"] for p in long.points} == {"elastica"}
    assert all(p.config.start == {"waves": 1} for p in long.points)
    for p in (root / "flower_sweep").glob("*.toml"):
        stages = load_sweep(p).points[0].config.stages
        assert [(s.get("name"), s["optimizer"], s["fmax"]) for s in stages] == [
            ("shallow", "LBFGS", 1e-3), (None, "LBFGS", 1e-4)]


def test_flower_compare_finds_each_row_of_the_csv_and_reports_what_differs(tmp_path, capsys):
    """examples/flower_sweep/compare.py: database rows against the serial script's CSV."""
    import csv as _csv

    from ase import Atoms
    from ase.db import connect

    compare = load_script("examples/flower_sweep/compare.py", "flower_compare")
    fields = ["series", "k", "nx", "ny", "layers", "seed", "ripples", "onset_ripples",
              "deep_ripples", "energy"]
    table = [["R", 0.5, 48, 12, 2, 0, 3, 20, 4, 2.61359],
             ["R", 0.5, 48, 12, 2, 1, 5, 19, 3, 2.78987]]
    with open(tmp_path / "old.csv", "w", newline="") as fh:
        w = _csv.writer(fh)
        w.writerow(fields)
        w.writerows(table)
    db = connect(tmp_path / "f.db")
    for seed, ripples, deep in ((0, 3, 4), (1, 5, 2)):
        config = {"sheet": {"nx": 48, "ny": 12, "layers": 2}, "metric": {"k": 0.5},
                  "relax": {"seed": seed}}
        db.write(Atoms("H"), sweep="flower_R", status="done", shallow_ripples=ripples,
                 onset_ripples=20 if seed == 0 else 19, ripples=deep,
                 shallow_energy=2.61359 if seed == 0 else 2.78987, data={"config": config})
    assert compare.main([str(tmp_path / "f.db"), "--csv", str(tmp_path / "old.csv")]) == 0
    out = capsys.readouterr().out
    assert "('R', 0.5, 48, 12, 2, 1): deep 3 -> 2" in out
    assert "series R: 2 of 2 points in the database, 1 agree" in out


def test_load_rebuilds_a_rows_sheet_and_calculator(tmp_path):
    """aseleaf.load("results.db@id=N"): the row's sheet with a live LeafCalculator, at the row's
    positions: the same energy as the row's, and it relaxes on."""
    import aseleaf
    from aseleaf.calculator import LeafCalculator
    from aseleaf.sweep import db as sweep_db
    from aseleaf.sweep.point import run_point

    sweep = load_sweep(write(tmp_path, BASE + '\n[sweep]\ngrid = { "metric.R" = [20.0, 30.0] }\n'))
    target = str(tmp_path / "results.db")
    db = sweep_db.connect(target)
    ids = [sweep_db.write_result(db, sweep, p, run_point(p.config)) for p in sweep.points]
    at = aseleaf.load(f"{target}@id={ids[1]}")
    row = db.get(id=ids[1])
    assert isinstance(at.calc, LeafCalculator) and len(at) == row.natoms == 128
    assert at.calc.parameters["metric"]["R"] == 30.0
    assert at.get_potential_energy() == pytest.approx(row.energy, rel=1e-12)
    assert at.info["db_id"] == ids[1] and at.info["metric_R"] == 30.0
    assert aseleaf.relax(at, fmax=1e-3, steps=10, progress=False).energy < row.energy
    assert aseleaf.load(f"{target}@point={row.point}").info["db_id"] == ids[1]
    for query, words in (("id=99", "no row matches"), ("sweep=sweep", "several rows match"),
                         ("bogus==", "bad query")):
        with pytest.raises(InputError, match=words):
            aseleaf.load(f"{target}@{query}")
    with pytest.raises(InputError, match="no such database"):
        aseleaf.load(str(tmp_path / "nope.db@id=1"))
    assert not (tmp_path / "nope.db").exists()


@pytest.mark.parametrize("old, new", [("sweep_db", "sweep.db"), ("sweep_run", "sweep.run"),
                                      ("sweep_run", "sweep.point")])
def test_the_old_sweep_module_names_still_import_with_a_deprecation_warning(
        old, new, moved_module_warns):
    """aseleaf.sweep_db and aseleaf.sweep_run moved into the aseleaf.sweep subpackage: for
    one release the old names give the same objects and one DeprecationWarning."""
    assert moved_module_warns(f"aseleaf.{old}", f"aseleaf.{new}", "aseleaf.sweep.") == 1


def test_sweep_plot_lowest_takes_each_points_row_of_lowest_energy(tmp_path, is_picture):
    """--lowest energy: of the starts of one point, the y of the lowest-energy row; --log."""
    from aseleaf import plots
    from aseleaf.sweep.db import aggregate

    table = [{"t": 1.0, "ell": 4.0, "energy": 43.0, "lam": 42.9},
             {"t": 1.0, "ell": 4.0, "energy": 47.2, "lam": 64.3},
             {"t": 1.0, "ell": 8.0, "energy": 68.4, "lam": 51.5},
             {"t": 1.0, "ell": 8.0, "energy": 136.1, "lam": 85.9, "x": None},
             {"t": 2.0, "ell": 4.0, "energy": 125.6, "lam": 64.3}]
    rows = aggregate(table, "ell", "lam", by="t", lowest="energy")
    assert [(r["by"], r["x"], r["mean"], r["n"], r["std"]) for r in rows] == [
        (1.0, 4.0, 42.9, 2, 0.0), (1.0, 8.0, 51.5, 2, 0.0), (2.0, 4.0, 64.3, 1, 0.0)]
    assert aggregate(table, "ell", "lam", by="t")[0]["mean"] == pytest.approx((42.9 + 64.3) / 2)
    with pytest.raises(InputError, match="--lowest 'E' is not a key of these rows"):
        aggregate(table, "ell", "lam", lowest="E")
    png = plots.sweep(rows, tmp_path / "lam.png", x="ell", y="lam", by="t", log=True,
                      lowest="energy")
    assert is_picture(png)


def test_a_point_hash_never_reads_as_a_number():
    """ase.db refuses a string value that float() reads; a config whose first 16 hex digits
    are such a string (found in a real sweep: "399017443e781084") takes the next 16."""
    import hashlib
    import json as _json

    from aseleaf.sweep import spec

    def digest(d):
        text = _json.dumps(d, sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    found = None
    for i in range(20_000):  # about 1 in 1,000 hex strings of 16 read as a float
        d = {"relax": {"seed": i}}
        if spec._reads_as_number(digest(d)[:16]):
            found = d
            break
    assert found is not None
    h = point_hash(found)
    assert h == digest(found)[16:32] and not spec._reads_as_number(h)
    assert point_hash({"relax": {"seed": 0}}) == digest({"relax": {"seed": 0}})[:16]


def test_remeasure_recomputes_a_rows_measures_from_its_state(tmp_path, capsys):
    """A row whose measures are stale (here: tampered with) gets this version's back from its
    stored state; lambda_min, which needs the Hessian, is kept; nothing is relaxed."""
    from aseleaf.sweep import db as sweep_db

    base = {**EDGE, "relax": {**EDGE["relax"], "steps": 300}}
    path = tmp_path / "edge.toml"
    path.write_text("\n".join(
        [f"[{sec}]\n" + "\n".join(f"{k} = {_toml_value(v)}" for k, v in tab.items())
         for sec, tab in base.items()])
        + '\n[sweep]\nstability = true\ngrid = { "relax.seed" = [0] }\n')
    sweep = load_sweep(path)
    from aseleaf.sweep.point import run_point

    r = run_point(sweep.points[0].config, stability=True)
    db = sweep_db.connect(str(tmp_path / "r.db"))
    row_id = sweep_db.write_result(db, sweep, sweep.points[0], r)
    true_mode, lam = db.get(id=row_id).edge_mode, db.get(id=row_id).lambda_min
    db.update(row_id, edge_mode=99, lambda_min=-7.0)
    assert main(["sweep", str(path), "--db", str(tmp_path / "r.db"), "--remeasure",
                 "--quiet"]) == 0
    assert "1 of 1 points measured again" in capsys.readouterr().out
    row = db.get(id=row_id)
    assert row.edge_mode == true_mode and row.data["measures"]["edge_mode"] == true_mode
    assert row.lambda_min == pytest.approx(lam) and row.energy == pytest.approx(r["energy"])


def _toml_value(v):
    import json as _json

    return _json.dumps(v)


def test_a_sweep_without_dask_names_the_extra_and_writes_nothing(tmp_path, monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "distributed" else real(name, *a))
    path = write(tmp_path, SWEEP)
    assert main(["sweep", str(path), "--db", str(tmp_path / "r.db")]) == 2
    assert "pip install 'aseleaf[sweep]'" in capsys.readouterr().err
    assert not (tmp_path / "r.db").exists() and not (tmp_path / "r.points").exists()
