"""aseleaf.io: read_frames, read_leaf_frame and load with their errors, AtomicPath and
write_json_atomic (a file is whole or not there), jsonable."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest
from ase import Atoms
from ase.io.trajectory import Trajectory

import aseleaf
from aseleaf import io
from aseleaf.calculator import LeafCalculator
from aseleaf.errors import InputError


def _sheet(seed):
    return aseleaf.strip(8, 3, "1 - y/12", period=7.5, noise=0.05, seed=seed)


@pytest.fixture(scope="module")
def traj(tmp_path_factory):
    """Three frames of one 8 × 3 × 2 strip written by ASE with its LeafCalculator attached
    (steps 0, 10, 20), and their positions and energies."""
    path = tmp_path_factory.mktemp("io") / "leaf.traj"
    positions, energies = [], []
    with Trajectory(str(path), "w") as t:
        for k, seed in enumerate((1, 2, 3)):
            at = _sheet(seed)
            energies.append(at.get_potential_energy())
            positions.append(at.positions.copy())
            at.info["step"] = 10 * k
            t.write(at)
    return path, positions, energies


# --- read_frames ----------------------------------------------------------------------------

@pytest.mark.parametrize("index, frame", [(-1, 2), (0, 0), (1, 1), (-3, 0)])
def test_read_frames_gives_one_frame_and_the_count(traj, index, frame):
    path, positions, _ = traj
    at, n = io.read_frames(path, index)
    assert n == 3 and at.info["step"] == 10 * frame
    np.testing.assert_array_equal(at.positions, positions[frame])


@pytest.mark.parametrize("index, frames", [(slice(None), [0, 1, 2]), (slice(1, None), [1, 2]),
                                           (slice(None, None, 2), [0, 2]), (slice(5, 9), [])])
def test_read_frames_of_a_slice_are_read_before_the_file_closes(traj, index, frames):
    path, positions, energies = traj
    got, n = io.read_frames(path, index)
    assert n == 3 and [f.info["step"] for f in got] == [10 * k for k in frames]
    assert [f.get_potential_energy() for f in got] == [energies[k] for k in frames]


@pytest.mark.parametrize("index, words", [(3, "frame 3 is not there"),
                                          (-4, "frame -4 is not there"),
                                          ("a", "frame 'a' is not there")])
def test_read_frames_names_a_frame_that_is_not_there(traj, index, words):
    path = traj[0]
    with pytest.raises(InputError) as info:
        io.read_frames(path, index)
    assert str(info.value).startswith(f"{str(path)!r}: {words} (")


def test_read_frames_errors_for_missing_empty_and_cut_files(tmp_path, traj):
    for missing in (tmp_path / "nope.traj", tmp_path):
        with pytest.raises(InputError) as info:
            io.read_frames(missing)
        assert str(info.value) == f"no such trajectory file: {str(missing)!r}"
    empty = tmp_path / "empty.traj"
    Trajectory(str(empty), "w").close()
    with pytest.raises(InputError) as info:
        io.read_frames(empty)
    assert str(info.value) == f"{str(empty)!r} holds no frames"
    cut = tmp_path / "cut.traj"
    cut.write_bytes(traj[0].read_bytes()[:40])
    with pytest.raises(InputError, match=r"is not a readable ASE trajectory \(\w+"):
        io.read_frames(cut)


# --- read_leaf_frame and load ---------------------------------------------------------------

def test_read_leaf_frame_gives_the_frame_as_read_and_the_calculators_parameters(traj):
    path, positions, energies = traj
    at, params = io.read_leaf_frame(path, 1)
    assert not isinstance(at.calc, LeafCalculator)  # as read: no sheet built
    assert at.get_potential_energy() == energies[1]
    assert set(params) == {"sheet", "metric", "K", "contact"}
    assert params["sheet"] == {"nx": 8, "ny": 3, "layers": 2, "geometry": "strip",
                               "period": 7.5, "origin": "center", "a": 1.0}
    assert params["metric"] == {"kind": "expression", "sqrt_gxx": "1 - y/12"}
    assert (params["K"], params["contact"]) == (1.0, None)


def _foreign(path, calc):
    at = Atoms("H2", positions=[[0, 0, 0], [0, 0, 0.74]], cell=np.eye(3) * 5)
    if calc is not None:
        at.calc = calc(at)
        at.get_potential_energy()
    with Trajectory(str(path), "w") as t:
        t.write(at)
    return path


@pytest.mark.parametrize("calc", [
    None,
    lambda at: __import__("ase.calculators.emt", fromlist=["EMT"]).EMT(),
    lambda at: __import__("ase.calculators.singlepoint", fromlist=["x"]).SinglePointCalculator(
        at, energy=1.0),
], ids=["no calculator", "EMT", "single point"])
def test_a_trajectory_not_written_by_aseleaf_is_named(tmp_path, calc):
    path = _foreign(tmp_path / "h2.traj", calc)
    for read in (io.read_leaf_frame, io.load):
        with pytest.raises(InputError) as info:
            read(path)
        assert str(info.value) == (f"{str(path)!r} was not written by aseleaf: its frames carry "
                                   "no LeafCalculator sheet and metric")


@pytest.mark.parametrize("index", [0, 1, -1])
def test_load_rebuilds_a_live_calculator_for_the_frame(traj, index):
    path, positions, energies = traj
    at = io.load(path, index)
    assert isinstance(at.calc, LeafCalculator)
    np.testing.assert_array_equal(at.positions, positions[index])
    assert at.get_potential_energy() == pytest.approx(energies[index], rel=1e-13)
    ref = _sheet(1)
    np.testing.assert_array_equal(at.get_array("material"), ref.get_array("material"))
    np.testing.assert_array_equal(at.get_tags(), ref.get_tags())
    at.positions[0, 2] += 0.1  # live: a moved sheet has a new energy
    assert at.get_potential_energy() != pytest.approx(energies[index], rel=1e-6)


def test_load_refuses_a_frame_whose_atoms_do_not_match_its_sheet(tmp_path):
    sheet = _sheet(1)
    ten = Atoms("C10", positions=np.arange(30.0).reshape(10, 3))
    ten.calc = sheet.calc  # the 48-atom sheet's calculator on ten atoms
    path = tmp_path / "ten.traj"
    with Trajectory(str(path), "w") as t:
        t.write(ten)
    with pytest.raises(InputError) as info:
        io.load(path)
    assert str(info.value) == f"{str(path)!r}: 10 atoms do not match its sheet (48 atoms)"


# --- AtomicPath, write_json_atomic ----------------------------------------------------------

def test_atomic_path_renames_onto_the_target_on_success(tmp_path):
    target = tmp_path / "new" / "deeper" / "out.txt"  # its folders are made
    with io.AtomicPath(target) as tmp:
        assert tmp.parent == target.parent and tmp != target
        assert tmp.name.startswith(".out.txt.") and tmp.name.endswith(".part")
        tmp.write_text("whole")
        assert not target.exists()
    assert target.read_text() == "whole" and os.listdir(target.parent) == ["out.txt"]
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_atomic_path_keeps_the_old_file_when_the_body_fails(tmp_path, error):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(error):
        with io.AtomicPath(target) as tmp:
            tmp.write_text("half")
            raise error("stopped")
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["out.txt"]


def test_write_json_atomic_writes_indented_json_in_the_given_order(tmp_path):
    path = tmp_path / "summary.json"
    io.write_json_atomic(path, {"z": np.float64(1.5), "a": [np.int64(2), Path("/p")],
                                "arr": np.array([[1, 2]])})
    assert path.read_text() == ('{\n  "z": 1.5,\n  "a": [\n    2,\n    "/p"\n  ],\n  "arr": [\n'
                                '    [\n      1,\n      2\n    ]\n  ]\n}\n')


def test_write_json_atomic_leaves_the_old_file_when_a_value_is_not_json(tmp_path):
    path = tmp_path / "summary.json"
    io.write_json_atomic(path, {"energy": 1.0})
    with pytest.raises(TypeError, match="not JSON serialisable: complex"):
        io.write_json_atomic(path, {"energy": 2.0, "bad": 1j})
    assert json.loads(path.read_text()) == {"energy": 1.0}
    assert os.listdir(tmp_path) == ["summary.json"]


@pytest.mark.parametrize("value, expected", [
    (np.float32(0.5), 0.5), (np.int64(-3), -3), (np.bool_(False), False),
    (np.array([1.5, 2.5]), [1.5, 2.5]), (np.zeros((2, 0)), [[], []]),
    (Path("a/b.traj"), "a/b.traj"),
])
def test_jsonable_turns_numpy_and_paths_into_json(value, expected):
    out = io.jsonable(value)
    assert out == expected and type(out) is type(expected)


@pytest.mark.parametrize("value, name", [({1}, "set"), (object(), "object"), (b"x", "bytes")])
def test_jsonable_refuses_the_rest_by_type(value, name):
    with pytest.raises(TypeError) as info:
        io.jsonable(value)
    assert str(info.value) == f"not JSON serialisable: {name}"
