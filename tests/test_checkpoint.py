"""aseleaf.checkpoint: what optimizer_state captures and restore_optimizer_state puts back,
save -> load round trips, atomic writes, and load's errors for files that are not checkpoints."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from aseleaf import checkpoint
from aseleaf.errors import InputError


class _Inner:
    def __init__(self):
        self.count = 3
        self.hist = [np.array([1.0, 2.0]), np.array([3.0, 4.0])]
        self.deeper = _Leaf()


class _Leaf:
    def __init__(self):
        self.hidden = 7.0


class _Opt:
    """An optimizer-shaped object with one attribute of every kind _capture meets."""

    def __init__(self):
        self.a = 0.1
        self.dt = np.float64(0.25)
        self.n = np.int64(4)
        self.flag = np.bool_(True)
        self.name = "fire"
        self.nothing = None
        self.v = np.arange(6.0).reshape(2, 3)
        self.ids = np.array([3, 1, 2])
        self.objs = np.array([{"x": 1}], dtype=object)
        self.s = [np.ones(3), np.zeros(3)]
        self.rho = [0.5, np.float64(2.0), 3]
        self.empty = []
        self.words = ["a", "b"]
        self.table = {"k": 1}
        self.method = lambda: None
        self.state = _Inner()
        # the run's plumbing, never captured
        self.atoms, self.nsteps, self.fmax, self.logfile = object(), 12, 1e-3, "-"


def test_optimizer_state_keeps_the_plain_attributes_one_level_down():
    state = checkpoint.optimizer_state(_Opt())
    assert state["scalars"] == {"a": 0.1, "dt": 0.25, "n": 4, "flag": True, "name": "fire",
                                "nothing": None, "state.count": 3}
    assert [type(state["scalars"][k]) for k in ("dt", "n", "flag")] == [float, int, bool]
    assert state["lists"] == {"s": 2, "rho": 3, "empty": 0, "state.hist": 2}
    assert sorted(state["arrays"]) == ["ids", "rho", "s", "state.hist", "v"]
    np.testing.assert_array_equal(state["arrays"]["s"], [[1, 1, 1], [0, 0, 0]])
    np.testing.assert_array_equal(state["arrays"]["rho"], [0.5, 2.0, 3.0])
    np.testing.assert_array_equal(state["arrays"]["state.hist"], [[1, 2], [3, 4]])
    assert state["arrays"]["ids"].dtype == np.array([1]).dtype


def test_restore_puts_each_kind_back():
    state = checkpoint.optimizer_state(_Opt())
    fresh = _Opt()
    for name in ("a", "dt", "v", "s", "rho", "empty", "name"):
        setattr(fresh, name, None)
    fresh.state.count, fresh.state.hist = 0, None
    checkpoint.restore_optimizer_state(fresh, state)
    assert (fresh.a, fresh.dt, fresh.name, fresh.empty) == (0.1, 0.25, "fire", [])
    np.testing.assert_array_equal(fresh.v, np.arange(6.0).reshape(2, 3))
    assert fresh.v is not state["arrays"]["v"]  # a copy: the restored run cannot alter the state
    assert isinstance(fresh.s, list) and len(fresh.s) == 2
    np.testing.assert_array_equal(fresh.s[0], np.ones(3))
    assert fresh.rho == [0.5, 2.0, 3.0] and all(type(x) is float for x in fresh.rho)
    assert fresh.state.count == 3 and [list(h) for h in fresh.state.hist] == [[1, 2], [3, 4]]


def _strip():
    import aseleaf

    return aseleaf.strip(8, 3, "1 - y/12", period=7.5, noise=0.05, seed=2)


@pytest.mark.parametrize("name", ["FIRE", "LBFGS"])
def test_an_ase_optimizer_restored_from_the_file_follows_the_original_step_for_step(tmp_path,
                                                                                    name):
    import ase.optimize

    cls = getattr(ase.optimize, name)
    a, b = _strip(), _strip()
    oa = cls(a, logfile=None)
    oa.run(fmax=1e-12, steps=7)
    path = tmp_path / "ck.npz"
    checkpoint.save(path, step=oa.nsteps, positions=a.positions, cell=a.cell.array, opt=oa,
                    meta={})
    saved = checkpoint.load(path)
    ob = cls(b, logfile=None)
    checkpoint.restore_optimizer_state(ob, saved["optimizer"])
    b.positions, b.cell, ob.nsteps = saved["positions"], saved["cell"], saved["step"]
    oa.run(fmax=1e-12, steps=5)
    ob.run(fmax=1e-12, steps=5)
    np.testing.assert_array_equal(a.positions, b.positions)


# --- save -> load ---------------------------------------------------------------------------

@pytest.mark.parametrize("extra", [
    {},
    {"orig_cell": np.diag([7.5, 20.0, 20.0]), "target_steps": 900, "finished": True,
     "wall_s": 12.5, "history": [(0, 3.5, 0.25), (1, 3.25, 0.125)]},
])
def test_save_then_load_gives_back_what_was_saved(tmp_path, extra):
    rng = np.random.default_rng(0)
    pos, cell = rng.normal(size=(48, 3)), np.diag([7.5, 20.0, 20.0])
    meta = {"optimizer": "FIRE", "calc": {"sheet": {"nx": 8, "period": 7.5}, "K": 1.0},
            "user": {"path": Path("/x/y"), "n": np.int64(3), "v": np.array([1.0, 2.0])}}
    path = tmp_path / "ck.npz"
    checkpoint.save(path, step=41, positions=pos, cell=cell, opt=_Opt(), meta=meta, **extra)
    got = checkpoint.load(path)
    assert got["step"] == 41
    assert got["meta"] == {"optimizer": "FIRE", "calc": {"sheet": {"nx": 8, "period": 7.5},
                                                         "K": 1.0},
                           "user": {"path": "/x/y", "n": 3, "v": [1.0, 2.0]}}
    np.testing.assert_array_equal(got["positions"], pos)
    np.testing.assert_array_equal(got["cell"], cell)
    assert got["target_steps"] == extra.get("target_steps")
    assert got["finished"] is extra.get("finished", False)
    assert got["wall_s"] == extra.get("wall_s", 0.0)
    assert got["history"] == [list(map(float, r)) for r in extra.get("history", [])]
    if "orig_cell" in extra:
        np.testing.assert_array_equal(got["orig_cell"], extra["orig_cell"])
    else:
        assert got["orig_cell"] is None
    want = checkpoint.optimizer_state(_Opt())
    assert got["optimizer"]["scalars"] == want["scalars"]
    assert got["optimizer"]["lists"] == want["lists"]
    assert sorted(got["optimizer"]["arrays"]) == sorted(want["arrays"])
    for k, v in want["arrays"].items():
        np.testing.assert_array_equal(got["optimizer"]["arrays"][k], v)


def test_a_checkpoint_holds_no_pickles(tmp_path):
    path = tmp_path / "ck.npz"
    checkpoint.save(path, step=0, positions=np.zeros((2, 3)), cell=np.eye(3), opt=_Opt(),
                    meta={})
    with np.load(path, allow_pickle=False) as z:
        assert all(z[k].dtype != object for k in z.files)
        header = json.loads(str(z["header"]))
    assert header["format"] == "aseleaf-checkpoint-1"


def test_a_new_checkpoint_replaces_the_old_one_whole(tmp_path):
    path = tmp_path / "run" / "ck.npz"  # the folder is made
    for step in (10, 20):
        checkpoint.save(path, step=step, positions=np.full((2, 3), step), cell=np.eye(3),
                        opt=_Opt(), meta={})
    got = checkpoint.load(path)
    assert got["step"] == 20 and got["positions"][0, 0] == 20
    assert os.listdir(path.parent) == ["ck.npz"]
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask  # not mkstemp's 0600


def test_a_save_that_fails_midway_leaves_the_previous_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "ck.npz"
    checkpoint.save(path, step=10, positions=np.ones((2, 3)), cell=np.eye(3), opt=_Opt(),
                    meta={"k": 1})
    before = path.read_bytes()

    def dying_savez(fh, **payload):
        fh.write(b"PK\x03\x04 half a zip")
        raise OSError("No space left on device")

    monkeypatch.setattr(np, "savez", dying_savez)
    with pytest.raises(OSError, match="No space left"):
        checkpoint.save(path, step=20, positions=np.zeros((2, 3)), cell=np.eye(3), opt=_Opt(),
                        meta={"k": 1})
    assert path.read_bytes() == before and os.listdir(tmp_path) == ["ck.npz"]
    assert checkpoint.load(path)["step"] == 10


def test_meta_that_is_not_json_is_refused_before_the_file_is_touched(tmp_path):
    path = tmp_path / "ck.npz"
    with pytest.raises(TypeError, match="not JSON serialisable: set"):
        checkpoint.save(path, step=1, positions=np.zeros((2, 3)), cell=np.eye(3), opt=_Opt(),
                        meta={"bad": {1, 2}})
    assert os.listdir(tmp_path) == []


# --- load's errors --------------------------------------------------------------------------

def _npz(path, **arrays):
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize("make, words", [
    (lambda p: p, "no checkpoint at {p!r}"),
    (lambda p: (p.mkdir(), p)[1], "no checkpoint at {p!r}"),
    (lambda p: _npz(p, header=np.array(json.dumps({"format": "other-2"}))),
     "{p!r} is not an aseleaf checkpoint"),
    (lambda p: _npz(p, positions=np.zeros(3)),
     "{p!r} is not a readable aseleaf checkpoint (KeyError: "),
    (lambda p: _npz(p, header=np.array("{not json")),
     "{p!r} is not a readable aseleaf checkpoint (JSONDecodeError: "),
    (lambda p: _npz(p, header=np.array([{"format": "aseleaf-checkpoint-1"}], dtype=object)),
     "{p!r} is not a readable aseleaf checkpoint (ValueError: "),
    (lambda p: (p.write_bytes(b"garbage" * 20), p)[1],
     "{p!r} is not a readable aseleaf checkpoint ("),
])
def test_load_refuses_what_is_not_a_checkpoint(tmp_path, make, words):
    path = make(tmp_path / "ck.npz")
    with pytest.raises(InputError) as info:
        checkpoint.load(path)
    assert str(info.value).startswith(words.format(p=str(tmp_path / "ck.npz")))


def test_load_refuses_a_checkpoint_cut_short(tmp_path):
    path = tmp_path / "ck.npz"
    checkpoint.save(path, step=3, positions=np.zeros((100, 3)), cell=np.eye(3), opt=_Opt(),
                    meta={})
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(InputError, match="is not a readable aseleaf checkpoint"):
        checkpoint.load(path)


def test_load_takes_an_older_checkpoint_without_the_later_fields(tmp_path):
    header = {"format": "aseleaf-checkpoint-1", "step": 5, "meta": {"a": 1}, "scalars": {},
              "lists": {}}
    path = _npz(tmp_path / "old.npz", header=np.array(json.dumps(header)),
                positions=np.zeros((2, 3)), cell=np.eye(3))
    got = checkpoint.load(path)
    assert (got["step"], got["meta"], got["target_steps"], got["finished"], got["wall_s"],
            got["history"], got["orig_cell"]) == (5, {"a": 1}, None, False, 0.0, [], None)
