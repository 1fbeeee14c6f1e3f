"""aseleaf.run: Guard's limits and last good state, StopRequest's signals, open_trajectory's cut
back on resume, and Run's files (frames, history, checkpoints) on a fresh, resumed, stopped and
diverged loop, with ASE's FIRE on a 48-atom strip."""

from __future__ import annotations

import os
import signal
import threading
import types

import numpy as np
import pytest
from ase.io import read
from ase.io.trajectory import Trajectory
from ase.optimize import FIRE

import aseleaf
from aseleaf import checkpoint, run
from aseleaf.errors import RelaxDiverged
from aseleaf.run import MAX_STRETCH, Guard, Run, StopRequest, open_trajectory


def _strip():
    return aseleaf.strip(8, 3, "1 - y/12", period=7.5, noise=0.05, seed=2)


def _steps(path):
    return [f.info["step"] for f in read(path, ":")]


# --- Guard ----------------------------------------------------------------------------------

HINT = ("the step size (maxstep = 0.2) may be too large for this sheet, or the metric asks for "
        "strains the lattice cannot follow")


@pytest.fixture
def guarded():
    at = _strip()
    at.get_forces()
    return at, Guard(at, maxstep=0.2)


def test_guard_keeps_the_state_of_every_tenth_step_it_passes(guarded):
    at, g = guarded
    start = at.positions.copy()
    assert g.good[2] == 0 and g.ok
    for step in (1, 5, 9):
        at.positions[0, 2] += 0.01
        at.get_forces()
        g.check(step)
    assert g.good[2] == 0
    np.testing.assert_array_equal(g.good[0], start)
    g.check(10)
    assert g.good[2] == 10
    np.testing.assert_array_equal(g.good[0], at.positions)
    assert g.good[0] is not at.positions  # a copy


def test_guard_restore_puts_back_positions_cell_and_step(guarded):
    at, g = guarded
    start, cell = at.positions.copy(), at.cell.array.copy()
    at.positions += 1.0
    at.cell[0, 0] += 2.0
    g.restore()
    np.testing.assert_array_equal(at.positions, start)
    np.testing.assert_array_equal(at.cell.array, cell)
    assert at.info["step"] == 0


@pytest.mark.parametrize("spoil", [
    lambda r: r.__setitem__("energy", np.nan),
    lambda r: r.__setitem__("energy", np.inf),
    lambda r: r["forces"].__setitem__((3, 1), -np.inf),
    lambda r: r.pop("forces"),
])
def test_guard_stops_at_non_finite_energy_or_forces(guarded, spoil):
    at, g = guarded
    g.check(10)
    spoil(at.calc.results)
    with pytest.raises(RelaxDiverged) as info:
        g.check(13)
    assert str(info.value) == (f"relaxation stopped: non-finite energy or forces at step 13; "
                               f"{HINT}. The last good state (step 10) is kept")
    assert not g.ok


def test_guard_allows_the_energy_up_to_100_times_the_first_plus_n(guarded):
    at, g = guarded
    e0 = at.calc.results["energy"]
    g.check(0)
    limit = 100 * abs(e0) + len(at)
    at.calc.results["energy"] = limit
    g.check(1)
    at.calc.results["energy"] = limit * (1 + 1e-12)
    with pytest.raises(RelaxDiverged) as info:
        g.check(2)
    assert str(info.value) == (f"relaxation stopped: energy rose from {e0:.6g} to "
                               f"{limit * (1 + 1e-12):.6g} K a^3 by step 2; {HINT}. The last "
                               "good state (step 0) is kept")


def test_guard_checks_the_stretch_every_tenth_step(guarded, monkeypatch):
    at, g = guarded
    monkeypatch.setattr(at.calc, "max_stretch", lambda: MAX_STRETCH)
    g.check(10)  # at the limit: fine
    monkeypatch.setattr(at.calc, "max_stretch", lambda: 10.5)
    g.check(11)  # not a tenth step: not looked at
    with pytest.raises(RelaxDiverged) as info:
        g.check(20)
    assert str(info.value) == ("relaxation stopped: a bond is stretched 10.5× its rest length "
                               "at step 20 (atoms flying apart; limit 10.0×); "
                               f"{HINT}. The last good state (step 10) is kept")
    assert g.good[2] == 10


# --- StopRequest ----------------------------------------------------------------------------

@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_asks_to_stop_and_a_second_interrupts(sig):
    before = signal.getsignal(sig)
    with StopRequest() as stop:
        assert not stop.requested
        os.kill(os.getpid(), sig)
        assert stop.requested and stop.signum == sig
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), sig)
    assert signal.getsignal(sig) is before


def test_a_disabled_stop_request_and_one_off_the_main_thread_install_nothing():
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with StopRequest(enabled=False) as stop:
        assert {s: signal.getsignal(s) for s in before} == before and stop._old == {}
    seen = []

    def worker():
        with StopRequest() as s:
            seen.append(dict(s._old))

    t = threading.Thread(target=worker)
    t.start()
    t.join()
    assert seen == [{}] and {s: signal.getsignal(s) for s in before} == before


# --- open_trajectory ------------------------------------------------------------------------

@pytest.fixture
def four_frames(tmp_path):
    """A trajectory of steps 0, 10, 20, 30 (the calculator attached, as Run writes it)."""
    path = tmp_path / "leaf.traj"
    at = _strip()
    with Trajectory(str(path), "w") as t:
        for step in (0, 10, 20, 30):
            at.positions[0, 2] = 0.01 * step
            at.info["step"] = step
            at.get_potential_energy()
            t.write(at)
    return path, at


@pytest.mark.parametrize("keep, steps", [(20, [0, 10, 20]), (25, [0, 10, 20]), (0, [0]),
                                         (30, [0, 10, 20, 30]), (-1, [])])
def test_a_resumed_trajectory_keeps_the_frames_up_to_the_checkpoint(four_frames, keep, steps):
    path, at = four_frames
    with open_trajectory(path, at, keep_through=keep) as t:
        at.info["step"] = 99
        t.write()
    assert _steps(path) == steps + [99]
    kept = aseleaf.load(path, 0) if steps else None  # still an aseleaf trajectory
    assert kept is None or kept.info["step"] == 0 and len(kept) == len(at)


def test_without_keep_through_the_trajectory_starts_anew(four_frames):
    path, at = four_frames
    with open_trajectory(path, at, keep_through=None) as t:
        at.info["step"] = 5
        t.write()
    assert _steps(path) == [5]


@pytest.mark.parametrize("damage, steps", [
    (lambda data: data[: len(data) - 100], [0, 10, 20]),  # the last frame cut by a kill
    (lambda data: b"not a trajectory at all", []),
])
def test_a_damaged_trajectory_keeps_what_can_be_read(four_frames, damage, steps):
    path, at = four_frames
    path.write_bytes(damage(path.read_bytes()))
    with open_trajectory(path, at, keep_through=30) as t:
        at.info["step"] = 40
        t.write()
    assert _steps(path) == steps + [40]
    assert not [p for p in os.listdir(path.parent) if p.endswith(".part")]


def test_a_missing_trajectory_is_begun_on_resume(tmp_path):
    at = _strip()
    path = tmp_path / "leaf.traj"
    with open_trajectory(path, at, keep_through=20) as t:
        at.info["step"] = 21
        t.write()
    assert _steps(path) == [21]


# --- Run ------------------------------------------------------------------------------------

@pytest.fixture
def saves(monkeypatch):
    """(step, finished) of every checkpoint Run saves, in order."""
    seen = []
    real = checkpoint.save

    def save(path, **kw):
        seen.append((kw["step"], kw["finished"]))
        real(path, **kw)

    monkeypatch.setattr(run._checkpoint, "save", save)
    return seen


def _run(at, tmp_path, steps, saved=None, fmax=1e-12, on_step=None, **kw):
    """Run FIRE on ``at`` to ``steps``; ``on_step(opt, n)`` is called after each step's
    frame."""
    opt = FIRE(at, logfile=None)
    kw = {"traj_interval": 10, "checkpoint_interval": 10, "checkpoint_seconds": None,
          "progress": False, "handle_signals": False, **kw}
    r = Run(at, at, opt, steps=steps, trajectory=tmp_path / "leaf.traj",
            checkpoint=tmp_path / "ck.npz", saved=saved, **kw)
    with r:
        if on_step is not None:
            opt.attach(lambda: on_step(opt, opt.nsteps), interval=1)
        r.loop(fmax)
    return r


def test_a_run_writes_frames_history_and_checkpoints(tmp_path, saves):
    at = _strip()
    r = _run(at, tmp_path, 25, meta={"who": "test"})
    assert not r.converged and r.start_step == 0 and not r.resumed
    assert _steps(tmp_path / "leaf.traj") == [0, 10, 20, 25]  # every 10th and the last
    assert [row[0] for row in r.history] == list(range(26))  # HISTORY_EVERY = 1
    assert r.history[-1][1] == at.get_potential_energy()
    assert saves == [(10, False), (20, False), (25, True)]  # out of steps: finished
    saved = checkpoint.load(tmp_path / "ck.npz")
    assert saved["step"] == 25 and saved["target_steps"] == 25 and saved["meta"] == {
        "who": "test"}
    assert saved["history"] == r.history
    np.testing.assert_array_equal(saved["positions"], at.positions)
    assert 0 < saved["wall_s"] <= r.wall_s_total


def test_a_run_that_converges_marks_its_checkpoint_finished(tmp_path, saves):
    r = _run(_strip(), tmp_path, 500, fmax=0.5)
    n = r.history[-1][0]
    assert r.converged and 0 < n < 10 and r.history[-1][2] < 0.5 <= r.history[-2][2]
    assert saves == [(n, True)]
    assert _steps(tmp_path / "leaf.traj") == [0, n]


def test_checkpoints_every_checkpoint_seconds(tmp_path, saves, monkeypatch):
    """A clock that advances 1 s a step: with checkpoint_seconds = 2.5, a save every 3 steps."""
    clock = [0.0]
    monkeypatch.setattr(run, "time", types.SimpleNamespace(perf_counter=lambda: clock[0]))

    def tick(opt, n):
        clock[0] += 1.0

    _run(_strip(), tmp_path, 10, checkpoint_interval=1000, checkpoint_seconds=2.5, on_step=tick)
    # the clock reads n + 1 at step n (it ticked at step 0 too); the loop began at 0
    assert saves == [(2, False), (5, False), (8, False), (10, True)]


def test_a_resumed_run_continues_history_frames_and_steps(tmp_path, saves):
    (tmp_path / "whole").mkdir()
    whole = _run(_strip(), tmp_path / "whole", 40)
    first = _strip()
    _run(first, tmp_path, 17)
    saved = checkpoint.load(tmp_path / "ck.npz")
    assert saved["step"] == 17
    again = _strip()
    again.positions = saved["positions"]
    r = _run(again, tmp_path, 40, saved=saved)
    assert r.resumed and r.start_step == 17
    assert _steps(tmp_path / "leaf.traj") == [0, 10, 17, 20, 30, 40]
    assert [row[0] for row in r.history] == list(range(41))
    np.testing.assert_allclose(np.array(r.history), np.array(whole.history), rtol=1e-12,
                               atol=0)
    assert saves[-2:] == [(30, False), (40, True)]
    assert r.wall_s_total > saved["wall_s"]


def test_a_stop_request_ends_the_loop_at_the_next_step(tmp_path, saves):
    def stop_at_7(opt, n):
        if n == 7:
            r_holder[0].stop.requested = True

    r_holder = []
    at = _strip()
    opt = FIRE(at, logfile=None)
    r = Run(at, at, opt, steps=100, trajectory=tmp_path / "leaf.traj",
            checkpoint=tmp_path / "ck.npz", traj_interval=5, checkpoint_interval=5,
            checkpoint_seconds=None, progress=False, handle_signals=False)
    r_holder.append(r)
    with r:
        opt.attach(lambda: stop_at_7(opt, opt.nsteps), interval=1)
        assert not r.loop(1e-12)
    assert r.history[-1][0] == 7
    assert _steps(tmp_path / "leaf.traj") == [0, 5, 7]
    assert saves == [(5, False), (7, False)]  # paused, not finished


@pytest.mark.parametrize("bad_step, good, interval, frames", [
    (13, 10, 10, [0, 10]),  # the good state's frame is there: not written again
    (25, 20, 4, [0, 4, 8, 12, 16, 20, 24, 20]),  # the frames after it, then the good state
])
def test_a_diverged_run_ends_at_its_last_good_state(tmp_path, saves, bad_step, good, interval,
                                                    frames):
    at = _strip()
    kept = {}

    def spoil(opt, n):
        if n == good:
            kept["positions"] = at.positions.copy()
        if n == bad_step:
            at.calc.results["energy"] = np.nan

    with pytest.raises(RelaxDiverged, match=f"at step {bad_step};.*state \\(step {good}\\)"):
        _run(at, tmp_path, 100, on_step=spoil, traj_interval=interval)
    np.testing.assert_array_equal(at.positions, kept["positions"])
    assert at.info["step"] == good
    assert _steps(tmp_path / "leaf.traj") == frames
    np.testing.assert_array_equal(read(tmp_path / "leaf.traj", -1).positions, kept["positions"])
    assert saves == [(k, False) for k in range(10, bad_step, 10)]  # none at the end


def test_a_resumed_run_that_diverges_before_its_next_tenth_step_keeps_the_resumed_state(
        tmp_path):
    _run(_strip(), tmp_path, 17)
    saved = checkpoint.load(tmp_path / "ck.npz")
    at = _strip()
    at.positions = saved["positions"]

    def spoil(opt, n):
        if n == 19:
            at.calc.results["energy"] = np.nan

    with pytest.raises(RelaxDiverged, match=r"at step 19;.*The last good state \(step 17\)"):
        _run(at, tmp_path, 40, saved=saved, on_step=spoil)
    np.testing.assert_array_equal(at.positions, saved["positions"])
    assert at.info["step"] == 17
    assert _steps(tmp_path / "leaf.traj") == [0, 10, 17]


def test_a_run_without_files_still_records_its_history(tmp_path):
    at = _strip()
    opt = FIRE(at, logfile=None)
    with Run(at, at, opt, steps=5, progress=False, handle_signals=False) as r:
        r.loop(1e-12)
    assert [row[0] for row in r.history] == [0, 1, 2, 3, 4, 5] and os.listdir(tmp_path) == []


def test_wall_s_total_adds_the_parts_resumed(tmp_path):
    at = _strip()
    opt = FIRE(at, logfile=None)
    saved = {"step": 0, "history": [], "wall_s": 100.0,
             "optimizer": checkpoint.optimizer_state(opt)}
    r = Run(at, at, opt, steps=1, saved=saved, started=0.0)
    assert r.wall_s_total >= 100.0 + run.time.perf_counter() - 1e-3
