"""Long runs: checkpoints, exact resume, Ctrl-C/SIGTERM/SIGKILL, guard rails, fuzzed input."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import aseleaf
from aseleaf.cli import EXIT_NOT_CONVERGED, main
from aseleaf.errors import InputError
from aseleaf.relax import RelaxDiverged


def _strip():
    return aseleaf.strip(24, 6, "1 - y/25", period=20.0, noise=0.02, seed=1)


@pytest.mark.parametrize("optimizer, free_period", [
    ("LeafLBFGS", False),
    ("LeafLBFGS", True),
    pytest.param("LBFGSB", False, marks=pytest.mark.slow),
    ("FIRE", False),
    pytest.param("LBFGS", False, marks=pytest.mark.slow),
    pytest.param("FIRE2", False, marks=pytest.mark.slow),
    pytest.param("FIRE", True, marks=pytest.mark.slow),
])
def test_resumed_run_follows_the_uninterrupted_one(tmp_path, optimizer, free_period):
    kw = dict(fmax=1e-9, optimizer=optimizer, free_period=free_period, progress=False,
              traj_interval=10,
              handle_signals=False)
    ref = _strip()
    r_ref = aseleaf.relax(ref, steps=240, **kw)
    ck, traj = tmp_path / "ck.npz", tmp_path / "leaf.traj"
    first = _strip()
    aseleaf.relax(first, steps=130, checkpoint=ck, checkpoint_interval=50, trajectory=traj, **kw)
    again = _strip()
    r = aseleaf.relax(again, steps=240, checkpoint=ck, resume=True, trajectory=traj, **kw)
    assert r.steps == r_ref.steps == 240 and r.initial == "resumed"
    np.testing.assert_allclose(again.positions, ref.positions, rtol=0, atol=1e-10)
    assert r.energy == pytest.approx(r_ref.energy, rel=1e-10)
    from ase.io import read

    steps = [f.info["step"] for f in read(traj, ":")]
    assert steps == sorted(set(steps)) and steps[0] == 0 and steps[-1] == 240
    assert np.all(np.diff(steps) == 10)  # no gap, no duplicate


def test_wall_s_total_is_wall_s_plus_the_parts_resumed(tmp_path):
    """A fresh run: equal. A resumed one: this part's wall_s plus the first part's."""
    ck = tmp_path / "ck.npz"
    kw = dict(fmax=1e-9, checkpoint=ck, progress=False, handle_signals=False)
    first = aseleaf.relax(_strip(), steps=30, **kw)
    assert first.wall_s_total == first.wall_s > 0
    second = aseleaf.relax(_strip(), steps=60, resume=True, **kw)
    # the checkpoint keeps the total as its last write saw it, a few ms before the first ended
    resumed = second.wall_s_total - second.wall_s
    assert first.wall_s_total - 0.05 < resumed <= first.wall_s_total
    assert second.wall_s_total > second.wall_s > 0


def test_resume_refuses_a_changed_run(tmp_path):
    ck = tmp_path / "ck.npz"
    aseleaf.relax(_strip(), steps=20, checkpoint=ck, progress=False, handle_signals=False)
    with pytest.raises(InputError, match="optimizer: 'LeafLBFGS' -> 'LBFGS'"):
        aseleaf.relax(_strip(), steps=40, optimizer="LBFGS", checkpoint=ck, resume=True,
                      progress=False)
    other = aseleaf.strip(24, 6, "1 - y/30", period=20.0)
    with pytest.raises(InputError, match="calc.metric.sqrt_gxx: '1 - y/25' -> '1 - y/30'"):
        aseleaf.relax(other, steps=40, checkpoint=ck, resume=True, progress=False)


def test_checkpoint_files_are_checked(tmp_path):
    bad = tmp_path / "ck.npz"
    bad.write_bytes(b"garbage")
    with pytest.raises(InputError, match="not a readable aseleaf checkpoint"):
        aseleaf.relax(_strip(), checkpoint=bad, resume=True, progress=False)
    with pytest.raises(InputError, match="no checkpoint at"):
        aseleaf.relax(_strip(), checkpoint=tmp_path / "none.npz", resume=True, progress=False)


def _inject(atoms, after, fault):
    calc, inner, calls = atoms.calc, atoms.calc.calculate, [0]

    def calculate(*a, **k):
        inner(*a, **k)
        calls[0] += 1
        if calls[0] > after:
            fault(calc)

    calc.calculate = calculate


@pytest.mark.parametrize("fault, match", [
    (lambda c: c.results["forces"].__setitem__((0, 0), np.nan), "non-finite energy or forces"),
    (lambda c: c.results.__setitem__("energy", 1e12), "energy rose from"),
    (lambda c: setattr(c, "_stretch2", 1e4), "stretched .* rest length"),  # max_stretch() 100
])
def test_guard_rails_stop_and_keep_the_last_good_state(tmp_path, fault, match):
    at = _strip()
    _inject(at, 35, fault)
    traj = tmp_path / "t.traj"
    with pytest.raises(RelaxDiverged, match=match + r".* step \d+.*last good state \(step 30\)"):
        aseleaf.relax(at, steps=200, fmax=1e-9, trajectory=traj, progress=False)
    assert np.all(np.isfinite(at.positions)) and at.info["step"] == 30
    from ase.io import read

    assert read(traj, -1).info["step"] == 30


CFG = """
[sheet]
nx = 40
ny = 8
period = 34.0
[metric]
sqrt_gxx = "1 - y/30"
[relax]
fmax = 1e-12
steps = {steps}
noise = 0.02
traj_interval = 10
checkpoint_interval = 100
"""


#: steps of the killed runs: fewer than relax()'s default needs for fmax 1e-12 here (2,915)
KILL_STEPS = 2000


def _run(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "aseleaf.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _wait_for(path, proc, timeout=120):
    t0 = time.time()
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout
        time.sleep(0.05)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    cfg = d / "run.toml"
    cfg.write_text(CFG.format(steps=KILL_STEPS))
    assert main(["relax", str(cfg), "--out", str(d / "out"), "--quiet"]) == EXIT_NOT_CONVERGED
    return cfg, json.loads((d / "out" / "summary.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_killed_cli_run_resumes_to_the_same_result(tmp_path, reference, sig):
    cfg, ref = reference
    out = tmp_path / "out"
    p = _run(["relax", str(cfg), "--out", str(out), "--quiet"])
    _wait_for(out / "checkpoint.npz", p)
    time.sleep(0.3)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    if sig == signal.SIGKILL:
        assert p.returncode == -signal.SIGKILL
    else:
        assert p.returncode == 130, err
        summary = json.loads((out / "summary.json").read_text())
        assert summary["interrupted"] and not summary["converged"]
        assert 0 < summary["steps"] < KILL_STEPS
    summary_stop = summary["steps"] if sig != signal.SIGKILL else None
    # both forms: --resume DIR, and --resume --out DIR
    form = ["--resume", str(out)] if sig == signal.SIGTERM else ["--resume", "--out", str(out)]
    assert main(["relax", *form, "--quiet"]) == EXIT_NOT_CONVERGED
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == ref["steps"] == KILL_STEPS
    assert summary["energy"] == pytest.approx(ref["energy"], rel=1e-9)
    from ase.io import read

    steps = [f.info["step"] for f in read(out / "leaf.traj", ":")]
    assert np.all(np.diff(steps) > 0)  # no duplicate, in order
    assert set(range(0, KILL_STEPS + 1, 10)) <= set(steps)  # no gap
    # beyond the regular frames at most the frame where a clean stop happened
    clean_stop_frame = 0 if sig == signal.SIGKILL else int(summary_stop % 10 != 0)
    assert len(steps) - (KILL_STEPS // 10 + 1) == clean_stop_frame


def test_resume_with_a_changed_config_says_what_changed(tmp_path, capsys):
    cfg = tmp_path / "run.toml"
    cfg.write_text(CFG.format(steps=50))
    out = tmp_path / "out"
    assert main(["relax", str(cfg), "--out", str(out), "--quiet"]) == EXIT_NOT_CONVERGED
    cfg.write_text(CFG.format(steps=80).replace("nx = 40", "nx = 42"))
    assert main(["relax", str(cfg), "--resume", "--out", str(out), "--quiet"]) == 2
    assert "sheet.nx: 40 -> 42" in capsys.readouterr().err
    cfg.write_text(CFG.format(steps=80))  # only the step budget changed: fine
    assert main(["relax", str(cfg), "--resume", "--out", str(out), "--quiet"]) == EXIT_NOT_CONVERGED
    assert json.loads((out / "summary.json").read_text())["steps"] == 80


def test_resume_names_one_folder(tmp_path, capsys):
    assert main(["relax", "--resume", str(tmp_path / "a"), "--out", str(tmp_path / "b")]) == 2
    assert "name two folders" in capsys.readouterr().err
    assert main(["relax", "--resume", str(tmp_path / "none")]) == 2
    assert "no checkpoint at" in capsys.readouterr().err
    assert main(["relax"]) == 2
    assert "give --out DIR (or --resume DIR" in capsys.readouterr().err


# --------------------------------------------------------------------------- fuzzing
_values = st.one_of(st.integers(-5, 40), st.floats(allow_nan=True, allow_infinity=True),
                    st.booleans(), st.text(max_size=12),
                    st.lists(st.integers(0, 3), max_size=3))
_expr = st.text(alphabet="xy0123456789.+-*/() episqrtcolnhab_[]'\"", max_size=30)
_keys = {"sheet": ["geometry", "nx", "ny", "layers", "period", "origin", "a", "K", "bogus"],
         "metric": ["sqrt_gxx", "kind", "sqrt_g0", "R", "k", "terms", "gxx", "gxy", "gyy"],
         "relax": ["optimizer", "fmax", "free_period", "initial", "seed", "noise",
                   "maxstep", "traj_interval", "wat"]}


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, "nan" if v != v else repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    return json.dumps(v) if isinstance(v, list) else str(v)


@st.composite
def configs(draw):
    lines = []
    for section, keys in _keys.items():
        if draw(st.booleans()) or section == "metric":
            lines.append(f"[{section}]")
            for key in draw(st.lists(st.sampled_from(keys), max_size=4, unique=True)):
                value = draw(_expr) if key in ("sqrt_gxx", "gxx", "gxy", "gyy") else draw(_values)
                if key in ("nx", "ny") and isinstance(value, int):
                    value = min(value, 12)
                lines.append(f"{key} = {_toml_value(value)}")
            if section == "relax":
                lines.append("steps = 3")
    if draw(st.booleans()):
        lines.insert(0, draw(st.text(max_size=10)))  # maybe not TOML at all
    return "\n".join(lines) + "\n"


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=configs())
def test_fuzzed_configs_end_in_a_clean_error_or_a_run(tmp_path, capsys, text):
    cfg = tmp_path / "fuzz.toml"
    cfg.write_text(text)
    out = tmp_path / f"out{abs(hash(text))}"
    code = main(["relax", str(cfg), "--out", str(out), "--quiet", "--overwrite"])
    err = capsys.readouterr().err
    assert code in (0, 2, EXIT_NOT_CONVERGED), (code, err)
    if code == 2:
        # the error, after at most the run's start-up line (an error found once it started)
        before = err[:err.index("aseleaf: error:")]
        assert before == "" or before.startswith("aseleaf relax: ") and before.count("\n") == 1
        assert "Traceback" not in err
    else:  # a run: it wrote its summary and kept to the step budget of its [relax] table
        summary = json.loads((out / "summary.json").read_text())
        assert np.isfinite(summary["energy"])
        assert summary["steps"] <= 3 or "steps = 3" not in text


@settings(max_examples=200, deadline=None)
@given(text=_expr)
def test_fuzzed_expressions_parse_or_fail_cleanly(text):
    """Any text is refused with a MetricError or gives a metric that evaluates on arrays:
    g_xx = (√g_xx)² where √g_xx is finite and > 0, NaN elsewhere, g_xy = 0, g_yy = 1;
    check() refuses exactly the metrics with a bad point, and todict() rebuilds it."""
    from aseleaf.metric import MetricError, from_dict, parse

    try:
        m = parse(text)
    except MetricError as exc:
        assert str(exc)
        return
    x, y = np.linspace(0, 3, 4), np.linspace(-1, 1, 4)
    with np.errstate(all="ignore"):
        s = np.broadcast_to(m.sqrt_gxx(x, y), x.shape)
        gxx, gxy, gyy = m.tensor(x, y)
        good = np.isfinite(s) & (s > 0)
        assert gxx.shape == gxy.shape == gyy.shape == x.shape
        np.testing.assert_array_equal(np.isnan(gxx), ~good)
        np.testing.assert_array_equal(gxx[good], s[good] ** 2)
    assert np.all(gxy == 0) and np.all(gyy == 1)
    if good.all():
        m.check(x, y)
    else:
        with pytest.raises(MetricError, match="must be finite and positive"):
            m.check(x, y)
    with np.errstate(all="ignore"):
        np.testing.assert_array_equal(from_dict(m.todict()).tensor(x, y)[0], gxx)


def test_no_stray_files_after_a_finished_run(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(CFG.format(steps=30))
    out = tmp_path / "out"
    assert main(["relax", str(cfg), "--out", str(out), "--quiet"]) == EXIT_NOT_CONVERGED
    assert sorted(os.listdir(out)) == ["checkpoint.npz", "leaf.glb", "leaf.traj", "summary.json"]
