"""aseleaf.sweep.db on SQLite, without relaxing anything: connect's errors, write_result's row
(key-value pairs, data, replacement in one transaction), done_points, rows and aggregate."""

from __future__ import annotations

import json

import numpy as np
import pytest
from ase import Atoms
from ase.calculators.singlepoint import SinglePointCalculator

from aseleaf.errors import InputError
from aseleaf.sweep import db as sweep_db
from aseleaf.sweep import parse_sweep


@pytest.fixture(scope="module")
def sweep():
    """Two metrics × two seeds of an 8 × 3 × 2 strip, and a swept list (start.modes)."""
    return parse_sweep({
        "sheet": {"nx": 8, "ny": 3, "period": 7.0, "origin": "edge"},
        "metric": {"kind": "linear", "sqrt_g0": 1.0, "R": 20.0},
        "relax": {"steps": 5, "initial": "waves"},
        "sweep": {"name": "demo", "grid": {"metric.R": [20.0, 30.0], "relax.seed": [0, 1]},
                  "zip": {"start.modes": [[[1, 0.5, 4.0]]]}}})


def _atoms(energy=2.5, n=4):
    at = Atoms("C" * n, positions=np.arange(3.0 * n).reshape(n, 3), cell=np.eye(3) * 9)
    forces = np.zeros((n, 3))
    forces[0] = [0.0, 0.3, 0.4]
    at.calc = SinglePointCalculator(at, energy=energy, forces=forces)
    return at


def _done(**changes):
    """A run_point result of a done point."""
    out = {"status": "done", "atoms": _atoms(), "converged": False, "fmax": 0.5,
           "steps": 40, "energy": 2.5, "wall_s": 1.25,
           "measures": {"ripples": 3, "amplitude": 0.5,
                        "lost": float("nan"), "far": float("inf"), "none": None,
                        "label": "wavy", "modes": [2, 3],
                        "waves": [{"y": 0.0, "m": 3}, {"y": 2.0, "m": 6}]}}
    return {**out, **changes}


@pytest.fixture
def db(tmp_path):
    return sweep_db.connect(tmp_path / "results.db")


# --- connect --------------------------------------------------------------------------------

@pytest.mark.parametrize("target, expected", [
    ("postgresql://u@h:5432/d", True), ("postgres://u@h/d", True), ("results.db", False),
    ("/x/postgresql://u@h/d", False), ("sqlite:///x.db", False),
])
def test_is_postgres_by_the_url_scheme(target, expected):
    assert sweep_db.is_postgres(target) is expected


def test_connect_makes_a_new_sqlite_database_and_opens_it_again(tmp_path):
    path = tmp_path / "new.db"
    db = sweep_db.connect(path)
    assert path.is_file() and db.count() == 0
    db.write(Atoms("H"), key_value_pairs={"point": "p"})
    assert sweep_db.connect(str(path), must_exist=True).count() == 1
    assert not (tmp_path / "new.db.lock").exists()  # SQLite's own locks, no lock file


@pytest.mark.parametrize("name, make, expected", [
    ("results.sqlite", None, "--db {t!r}: give a SQLite file ending in .db (ase db and ase gui "
                             "know it by that) or postgresql://user@host:port/dbname"),
    ("nowhere/results.db", None, "--db {t!r}: no such folder {d!r}"),
    ("gone.db", None, "no such database: {t!r} (a sweep's --db writes one)"),
    ("junk.db", lambda p: p.write_bytes(b"not sqlite at all" * 100),
     "--db {t!r} is not a readable ase.db SQLite file: "),
])
def test_connect_refuses_targets_it_cannot_use(tmp_path, name, make, expected):
    target = tmp_path / name
    if make is not None:
        make(target)
    with pytest.raises(InputError) as info:
        sweep_db.connect(str(target), must_exist=True)
    assert str(info.value).startswith(expected.format(t=str(target), d=str(target.parent)))
    assert sorted(p.name for p in tmp_path.iterdir()) == ([name] if make else [])


@pytest.mark.parametrize("error, expected", [
    (ImportError("No module named 'psycopg2'"),
     "--db {t!r} needs ase.db's PostgreSQL backend: pip install 'aseleaf[postgres]' "
     "(ase-db-backends, psycopg2-binary); No module named 'psycopg2'"),
    (RuntimeError("connection to server at \"h\" (1.2.3.4), port 5432 failed:\n\tConnection "
                  "refused\n"),
     "cannot reach the PostgreSQL database {t!r}: connection to server at \"h\" (1.2.3.4), "
     "port 5432 failed: Connection refused"),
])
def test_a_postgresql_target_that_cannot_be_used_is_one_line(monkeypatch, error, expected):
    """No server needed: ase.db's connect raises as psycopg2's absence or a refused
    connection would; the message is one line, whatever the driver's layout."""
    import ase.db

    def refuse(*args, **kwargs):
        raise error

    monkeypatch.setattr(ase.db, "connect", refuse)
    target = "postgresql://u@h:5432/d"
    with pytest.raises(InputError) as info:
        sweep_db.connect(target)
    assert str(info.value) == expected.format(t=target)


# --- write_result ---------------------------------------------------------------------------

def test_a_done_row_holds_the_atoms_the_swept_values_and_the_flat_measures(db, sweep):
    point = sweep.points[3]
    assert point.values == {"metric.R": 30.0, "relax.seed": 1, "start.modes": [[1, 0.5, 4.0]]}
    row = db.get(id=sweep_db.write_result(db, sweep, point, _done()))
    assert row.key_value_pairs == {
        "point": point.hash, "sweep": "demo", "status": "done", "metric_R": 30.0,
        "relax_seed": 1, "start_modes": "[[1, 0.5, 4.0]]", "converged": False, "steps": 40,
        "wall_s": 1.25, "ripples": 3, "amplitude": 0.5, "label": "wavy", "modes": "[2, 3]"}
    assert type(row.converged) is bool and type(row.steps) is int
    assert (row.natoms, row.energy, row.fmax) == (4, 2.5, pytest.approx(0.5))
    np.testing.assert_array_equal(row.toatoms().positions, _atoms().positions)
    assert row.data["config"] == json.loads(json.dumps(point.config.todict()))
    assert row.data["measures"]["waves"] == [{"y": 0.0, "m": 3}, {"y": 2.0, "m": 6}]
    assert row.data["measures"]["ripples"] == 3 and "stages" not in row.data


#: measures of NumPy and other types, and the key-value pair each becomes (None: no pair)
PLAIN = {"b1": (np.bool_(True), True), "b0": (np.bool_(False), False), "i64": (np.int64(7), 7),
         "u8": (np.uint8(7), 7), "i32": (np.int32(-2), -2), "f32": (np.float32(0.5), 0.5),
         "nan": (np.float64(np.nan), None), "inf": (np.float64(-np.inf), None),
         "true": (True, True), "pair": ((1, 2), "[1, 2]"), "table": ({"a": 1}, '{"a": 1}')}


def test_a_measure_of_a_numpy_type_is_kept_as_the_plain_value(db, sweep):
    result = _done(measures={k: v for k, (v, _) in PLAIN.items()})
    kvp = db.get(id=sweep_db.write_result(db, sweep, sweep.points[0], result)).key_value_pairs
    got = {k: kvp.get(k) for k in PLAIN}
    assert got == {k: want for k, (_, want) in PLAIN.items()}
    assert {k: type(v) for k, v in got.items()} == {k: type(want) for k, (_, want) in
                                                    PLAIN.items()}


def test_each_named_stage_adds_its_keys(db, sweep):
    stages = [{"stage": 0, "name": None, "energy": 3.0, "fmax": 0.9, "steps": 20,
               "converged": False, "measures": {}},
              {"stage": 1, "name": "shallow", "energy": 2.75, "fmax": 0.25, "steps": 30,
               "converged": True,
               "measures": {"ripples": 2, "waves": [{"y": 0.0, "m": 2}]}},
              {"stage": 2, "name": None, "energy": 2.5, "fmax": 0.5, "steps": 40,
               "converged": False}]
    row = db.get(id=sweep_db.write_result(db, sweep, sweep.points[0], _done(stages=stages)))
    kvp = row.key_value_pairs
    assert {k: v for k, v in kvp.items() if k.startswith("shallow_")} == {
        "shallow_energy": 2.75, "shallow_fmax": 0.25, "shallow_steps": 30,
        "shallow_converged": True, "shallow_ripples": 2}
    assert not any(k.startswith(("None_", "stage")) for k in kvp)
    assert [s["name"] for s in row.data["stages"]] == [None, "shallow", None]
    assert row.data["stages"][1]["measures"]["waves"] == [{"y": 0.0, "m": 2}]


def test_a_failed_row_keeps_the_error_short_in_its_keys_and_whole_in_its_data(db, sweep):
    error = "diverged: " + "x" * 600
    result = {"status": "failed", "error": error, "atoms": None, "wall_s": 0.5}
    row = db.get(id=sweep_db.write_result(db, sweep, sweep.points[1], result))
    assert row.status == "failed" and row.error == error[:500] and row.natoms == 0
    assert row.data["error"] == error and row.data["measures"] == {}
    assert "steps" not in row.key_value_pairs and "converged" not in row.key_value_pairs
    assert sweep_db.done_points(db) == set()


def test_writing_a_point_again_replaces_its_row(db, sweep):
    p, q = sweep.points[0], sweep.points[1]
    sweep_db.write_result(db, sweep, p, {"status": "failed", "error": "diverged: x"})
    other = sweep_db.write_result(db, sweep, q, _done())
    new = sweep_db.write_result(db, sweep, p, _done(energy=1.0))
    assert db.count() == 2 and db.count(point=p.hash) == 1
    assert db.get(point=p.hash).id == new and db.get(point=p.hash).status == "done"
    assert db.get(point=q.hash).id == other
    assert sweep_db.done_points(db) == {p.hash, q.hash}


def test_a_write_that_fails_keeps_the_old_row(db, sweep, monkeypatch):
    """The old row's delete and the new row's write are one transaction."""
    p = sweep.points[0]
    old = sweep_db.write_result(db, sweep, p, _done())

    def failing_write(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(db, "write", failing_write)
    with pytest.raises(RuntimeError, match="disk full"):
        sweep_db.write_result(db, sweep, p, _done(energy=1.0))
    monkeypatch.undo()
    assert [r.id for r in db.select(point=p.hash)] == [old]


# --- rows and aggregate ---------------------------------------------------------------------

def test_rows_are_the_done_rows_with_energy_and_natoms(db, sweep):
    for k, p in enumerate(sweep.points):
        result = _done(atoms=_atoms(energy=float(k), n=k + 2)) if k != 2 else {
            "status": "failed", "error": "diverged: y"}
        sweep_db.write_result(db, sweep, p, result)
    sweep_db.write_result(db, sweep, sweep.points[1],
                          _done(atoms=Atoms("C2", positions=[[0, 0, 0], [1, 0, 0]])))
    table = sweep_db.rows(db)
    assert sorted((r["metric_R"], r["relax_seed"], r.get("energy"), r["natoms"]) for r in table) \
        == [(20.0, 0, 0.0, 2), (20.0, 1, None, 2), (30.0, 1, 3.0, 5)]
    assert all(r["status"] == "done" and r["sweep"] == "demo" for r in table)
    assert [r["relax_seed"] for r in sweep_db.rows(db, "metric_R=30.0")] == [1]
    assert sweep_db.rows(db, "metric_R>100") == []


@pytest.mark.parametrize("query", ["bogus==", "metric_R=abc=1"])
def test_a_bad_query_says_how_to_write_one(db, sweep, query):
    sweep_db.write_result(db, sweep, sweep.points[0], _done())
    with pytest.raises(InputError) as info:
        sweep_db.rows(db, query)
    msg = str(info.value)
    assert msg.startswith(f"bad query {query!r}: ")
    assert msg.endswith("; write it as ase db does, e.g. 'sweep=flower_k,sheet_layers=2'")


TABLE = [{"R": 20.0, "E": 1.0, "L": 2}, {"R": 20.0, "E": 3.0, "L": 2},
         {"R": 20.0, "E": 5.0, "L": 2}, {"R": 30.0, "E": 4.0, "L": 2},
         {"R": 20.0, "E": 7.0, "L": 10}, {"R": 20.0, "E": None, "L": 10},
         {"R": None, "E": 9.0, "L": 10}, {"R": 10.0, "E": 2.0, "L": 3}]


def test_aggregate_gives_mean_min_max_std_and_count_of_each_group():
    assert sweep_db.aggregate(TABLE, "R", "E") == [
        {"by": None, "x": 10.0, "mean": 2.0, "min": 2.0, "max": 2.0, "std": 0.0, "n": 1},
        {"by": None, "x": 20.0, "mean": 4.0, "min": 1.0, "max": 7.0,
         "std": pytest.approx(np.std([1, 3, 5, 7], ddof=1)), "n": 4},
        {"by": None, "x": 30.0, "mean": 4.0, "min": 4.0, "max": 4.0, "std": 0.0, "n": 1}]


def test_aggregate_groups_by_a_key_in_its_numeric_order():
    out = sweep_db.aggregate(TABLE, "R", "E", by="L")
    assert [(g["by"], g["x"], g["mean"], g["n"]) for g in out] == [
        (2, 20.0, 3.0, 3), (2, 30.0, 4.0, 1), (3, 10.0, 2.0, 1), (10, 20.0, 7.0, 1)]
    assert out[0]["std"] == pytest.approx(2.0)
    named = [{"x": 1, "y": 1.0, "b": b} for b in ("b", "a")] + [{"x": 1, "y": 1.0, "b": 5}]
    assert [g["by"] for g in sweep_db.aggregate(named, "x", "y", by="b")] == [5, "a", "b"]


@pytest.mark.parametrize("table, kw, expected", [
    ([], {}, "no finished rows to plot (status=done) in this database or query"),
    (TABLE, {"x": "k"}, "--x 'k' is not a key of these rows; keys are E, L, R"),
    (TABLE, {"y": "energy"}, "--y 'energy' is not a key of these rows; keys are E, L, R"),
    (TABLE, {"by": "seed"}, "--by 'seed' is not a key of these rows; keys are E, L, R"),
])
def test_aggregate_names_a_key_that_is_not_there(table, kw, expected):
    with pytest.raises(InputError) as info:
        sweep_db.aggregate(table, **{"x": "R", "y": "E", **kw})
    assert str(info.value) == expected
