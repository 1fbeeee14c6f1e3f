"""The aseleaf command: relax and info, configs, and clean one-line errors (exit code 2)."""

import dataclasses
import json
import subprocess
import sys

import pytest

from aseleaf.cli import EXIT_NOT_CONVERGED, main

SMALL = """
[sheet]
nx = 16
ny = 4
period = 15.0
[metric]
sqrt_gxx = "1 - y/30"
[relax]
fmax = 1e-3
steps = 100
initial = "flat"
noise = 0.01
"""
SUMMARY_KEYS = {"energy", "fmax", "steps", "converged", "wall_s", "n_atoms", "n_bonds", "period",
                "config"}


def _write(tmp_path, text, name="run.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_relax_writes_traj_and_summary_and_info_reads_it(tmp_path, capsys):
    cfg = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["relax", str(cfg), "--out", str(out), "--quiet"]) == EXIT_NOT_CONVERGED
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["n_atoms"] == 16 * 4 * 2 and summary["period"] == 15.0
    assert summary["config"]["metric"] == {"kind": "expression", "sqrt_gxx": "1 - y/30"}
    assert summary["config"]["relax"]["steps"] == 100
    assert "energy" in capsys.readouterr().out
    assert main(["info", str(out / "leaf.traj"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["energy"] == pytest.approx(summary["energy"], rel=1e-12)
    assert info["n_bonds"] == summary["n_bonds"]
    assert not list(out.glob(".*part"))


def test_relax_refuses_to_overwrite_an_earlier_run(tmp_path, capsys):
    cfg = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["relax", str(cfg), "--out", str(out), "--quiet"]) == EXIT_NOT_CONVERGED
    before = (out / "summary.json").read_bytes()
    assert main(["relax", str(cfg), "--out", str(out), "--quiet"]) == 2
    assert "already holds leaf.traj, summary.json" in capsys.readouterr().err
    assert (out / "summary.json").read_bytes() == before


BAD_CONFIGS = [
    ("[sheet]\nnx = 2\n[metric]\nsqrt_gxx = '1'\n", "nx must be an integer ≥ 3, got 2"),
    ("[sheet]\nny = 1\nlayers = 1\n[metric]\nsqrt_gxx = '1'\n", "layers must be an integer ≥ 2"),
    ("[sheet]\nperiod = -3.0\n[metric]\nsqrt_gxx = '1'\n", "period must be a positive number"),
    ("[sheet]\nnx = 10\n[metric]\nsqrt_gxx = 'q*y'\n", "unknown name 'q'.*allowed names"),
    ("[sheet]\nnx = 10\nny = 30\n[metric]\nsqrt_gxx = '1 - y/10'\n",
     r"√g_xx = .* at material row y = "),
    ("[sheet]\nnx = 10\n[metric]\nkind = 'tensor'\ngxy = '3'\n", "not positive definite"),
    ("[sheet]\nnx = 10\nwidth = 3\n[metric]\nsqrt_gxx = '1'\n", "unknown key sheet.width"),
    ("[sheet]\nnx = 10\n[metric]\nsqrt_gxx = '1'\n[relx]\n", r"unknown section \[relx\]"),
    ("[sheet]\nnx = 'ten'\n[metric]\nsqrt_gxx = '1'\n", "sheet.nx = 'ten' should be an integer"),
    ("[sheet]\nnx = 10\n", r"the \[metric\] section is required"),
    ("[sheet\nnx = 10\n", "is not valid TOML"),
    ("[metric]\nsqrt_gxx = '1'\n[relax]\noptimizer = 'BFGS'\nfree_period = true\n",
     "free_period = true needs sheet.period"),
    ("[metric]\nsqrt_gxx = '1'\n[relax]\ninitial = 'taper'\n",
     "'taper' start is for cylinders, not this strip; starts for it: flat"),
]


@pytest.mark.parametrize("text, match", BAD_CONFIGS)
def test_bad_configs_are_one_line_errors(tmp_path, capsys, text, match):
    import re

    cfg = _write(tmp_path, text)
    out = tmp_path / "out"
    assert main(["relax", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert re.search(match, err), err
    assert "Traceback" not in err
    assert not out.exists()  # validated before any work started


def test_every_config_error_is_listed_at_once(tmp_path, capsys):
    cfg = _write(tmp_path, "[sheet]\nnx = 1\nlayers = 1\nbogus = 2\n[relax]\nfmax = -1\n")
    assert main(["relax", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    for part in ("nx must be", "layers must be", "unknown key sheet.bogus", "fmax = -1",
                 "[metric] section is required"):
        assert part in err


def test_missing_and_corrupt_files(tmp_path, capsys):
    assert main(["relax", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "no such config file" in capsys.readouterr().err
    assert main(["info", str(tmp_path / "nope.traj")]) == 2
    assert "no such trajectory file" in capsys.readouterr().err
    junk = tmp_path / "junk.traj"
    junk.write_bytes(b"this is not a trajectory" * 10)
    assert main(["info", str(junk)]) == 2
    assert "is not a readable ASE trajectory" in capsys.readouterr().err


def test_truncated_and_foreign_trajectories(tmp_path, capsys):
    from ase.build import bulk
    from ase.calculators.emt import EMT
    from ase.io import write

    cfg = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["relax", str(cfg), "--out", str(out), "--quiet"]) == EXIT_NOT_CONVERGED
    capsys.readouterr()
    data = (out / "leaf.traj").read_bytes()
    cut = tmp_path / "cut.traj"
    cut.write_bytes(data[: len(data) // 3])
    # ulm keeps whole frames: a file cut mid-frame reads or fails cleanly, never crashes
    code = main(["info", str(cut)])
    captured = capsys.readouterr()
    assert code in (0, 2) and "Traceback" not in captured.err
    assert ("energy" in captured.out) if code == 0 else captured.err.startswith("aseleaf: error:")
    cut.write_bytes(data[:40])
    assert main(["info", str(cut)]) == 2
    assert "aseleaf: error:" in capsys.readouterr().err
    cu = bulk("Cu")
    cu.calc = EMT()
    cu.get_potential_energy()
    write(tmp_path / "cu.traj", cu)
    assert main(["info", str(tmp_path / "cu.traj")]) == 2
    assert "was not written by aseleaf" in capsys.readouterr().err


def test_cli_subprocess_prints_no_traceback(tmp_path):
    cfg = _write(tmp_path, "[sheet]\nnx = 2\n[metric]\nsqrt_gxx = '1'\n")
    p = subprocess.run([sys.executable, "-m", "aseleaf.cli", "relax", str(cfg), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and p.stderr.startswith("aseleaf: error:")



@pytest.mark.slow
def test_paper_command_keeps_a_resumable_figure_resumable(tmp_path, capsys, monkeypatch):
    """`aseleaf paper Membrane_setup` twice: the second run resumes from the saved state."""
    from aseleaf import checkpoint
    from aseleaf.figures import membrane_setup as ms

    tiny = dataclasses.replace(ms.TINY, traj_interval=20)
    monkeypatch.setattr(ms, "QUICK", tiny)
    args = ["paper", "Membrane_setup", "--quick", "--out", str(tmp_path)]
    assert main(args) == 0
    first = json.loads((tmp_path / "Membrane_setup_summary.json").read_text())
    saved = checkpoint.load(tmp_path / "Membrane_setup.npz")
    assert saved["finished"] and saved["step"] == first["steps"] and not first["resumed"]
    assert main(args) == 0
    summary = json.loads((tmp_path / "Membrane_setup_summary.json").read_text())
    assert summary["resumed"] and summary["steps"] == first["steps"]
    assert summary["energy"] == pytest.approx(first["energy"], rel=1e-12)
    assert checkpoint.load(tmp_path / "Membrane_setup.npz")["step"] == saved["step"]
    capsys.readouterr()


def test_relax_says_plainly_whether_it_converged(tmp_path, capsys):
    """Exit 0 and "converged" only when fmax was reached; 4 and "not converged" otherwise."""
    loose = _write(tmp_path, SMALL.replace("fmax = 1e-3", "fmax = 0.5"), "loose.toml")
    assert main(["relax", str(loose), "--out", str(tmp_path / "a"), "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("converged: energy") and "aseleaf relax: 128 atoms (16×4×2 strip" in err
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["status"] == "converged"
    tight = _write(tmp_path, SMALL, "tight.toml")
    assert main(["relax", str(tight), "--out", str(tmp_path / "b")]) == EXIT_NOT_CONVERGED
    out, err = capsys.readouterr()
    assert out.splitlines()[-1].startswith("not converged: energy")
    assert "steps 100 of 100" in out and "LeafLBFGS to fmax 0.001 in at most 100 steps" in err
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["status"] == "not converged" and not summary["converged"]


def test_readme_config_block_shows_exactly_the_defaults():
    """The README's config block: every key at its default, so a reader can trust it."""
    import re
    from pathlib import Path

    from aseleaf.config import DEFAULTS, parse_config, tomllib

    readme = (Path(__file__).parents[1] / "README.md").read_text()
    block = re.search(r"A config: every key.*?```toml\n(.*?)```", readme, re.S).group(1)
    cfg = parse_config(tomllib.loads(block))
    assert cfg.sheet == DEFAULTS["sheet"] and cfg.relax == DEFAULTS["relax"]
    commented = set(re.findall(r"^# (\w+) =", block, re.M))
    written = set(re.findall(r"^(\w+) =", block, re.M))
    assert set(DEFAULTS["sheet"]) | set(DEFAULTS["relax"]) <= written | commented
    assert commented == {"period", "maxstep", "modes"}  # None by default / start options


STAGED = SMALL.replace("steps = 100", "steps = 60\noptimizer = \"FIRE\"") + """
[[stage]]
name = "shallow"
optimizer = "LBFGS"
steps = 40

[[stage]]
optimizer = "LBFGS"
fmax = 1e-5
steps = 50
"""


def test_relax_runs_the_stages_of_a_config_in_order(tmp_path, capsys):
    """[relax] (FIRE), then each [[stage]] from where the last ended: what relax() called
    three times gives; one trajectory and checkpoint a stage; the summary is the last's."""
    import numpy as np

    import aseleaf
    from aseleaf.config import load_config

    path = _write(tmp_path, STAGED)
    out = tmp_path / "out"
    code = main(["relax", str(path), "--out", str(out), "--quiet"])
    o, err = capsys.readouterr()
    assert "FIRE to fmax 0.001 in at most 60 steps, then LBFGS to 0.001 in 40, then LBFGS to " \
           "1e-05 in 50" in err
    summary = json.loads((out / "summary.json").read_text())
    assert [s["stage"] for s in summary["stages"]] == [0, 1, 2] and summary["stage"] == 2
    assert summary["stages"][1]["name"] == "shallow" and summary["config"]["stage"][1]["fmax"] \
        == 1e-5
    assert code == (0 if summary["converged"] else EXIT_NOT_CONVERGED)
    assert "stage 2 of 2: steps" in o.splitlines()[-1]
    for f in ("leaf.traj", "leaf.stage1.traj", "leaf.stage2.traj", "checkpoint.stage2.npz"):
        assert (out / f).is_file()
    cfg, at = load_config(path), None
    at = cfg.build()
    r = cfg.relax
    aseleaf.relax(at, fmax=1e-3, steps=60, optimizer="FIRE", initial="flat", seed=r["seed"],
                  noise=0.01, progress=False)
    aseleaf.relax(at, fmax=1e-3, steps=40, optimizer="LBFGS", progress=False)
    last = aseleaf.relax(at, fmax=1e-5, steps=50, optimizer="LBFGS", progress=False)
    assert summary["energy"] == pytest.approx(last.energy, rel=1e-12)
    assert summary["steps"] == last.steps
    np.testing.assert_allclose(aseleaf.load(out / "leaf.stage2.traj").positions, at.positions,
                               atol=1e-12)

    # a run stopped before its last stage: --resume runs the finished stages to their end at
    # once and the last one from the end of the one before, to the same result
    (out / "checkpoint.stage2.npz").unlink()
    (out / "leaf.stage2.traj").unlink()
    assert main(["relax", "--resume", str(out), "--quiet"]) == code
    again = json.loads((out / "summary.json").read_text())
    assert again["energy"] == summary["energy"] and again["steps"] == summary["steps"]
    assert [s["steps"] for s in again["stages"]] == [s["steps"] for s in summary["stages"]]


def test_readme_main_job_prints_the_minimum_to_ten_digits(tmp_path, capsys):
    """README's main job (examples/strip_comparison.toml): LeafNewton to fmax 1e-8 ends at
    the minimum, E = 1.3032479371 (README quotes these 10 digits); two runs here agree to
    2e-15, so 5e-11 is the rounding of the last quoted digit, not a tolerance for drift."""
    from pathlib import Path

    config = Path(__file__).resolve().parents[1] / "examples" / "strip_comparison.toml"
    assert main(["relax", str(config), "--out", str(tmp_path / "mj"), "--quiet"]) == 0
    out, _ = capsys.readouterr()
    assert out.startswith("converged: energy 1.3032479371 K a^3")
    summary = json.loads((tmp_path / "mj" / "summary.json").read_text())
    assert abs(summary["energy"] - 1.3032479371) < 5e-11 and summary["fmax"] < 1e-8
    assert summary["steps"] <= 20
    assert "1.3032479371" in (config.parents[1] / "README.md").read_text()


def test_version_and_a_missing_database_that_creates_nothing(tmp_path, capsys, monkeypatch):
    import aseleaf

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == (
        f"aseleaf {aseleaf.__version__}")
    monkeypatch.chdir(tmp_path)
    assert main(["sweep-plot", "nope.db", "--x", "a", "--y", "b"]) == 2
    assert "no such database: 'nope.db'" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_plot_refuses_a_trajectory_that_is_not_aseleafs(tmp_path, capsys):
    from ase.build import molecule
    from ase.calculators.emt import EMT
    from ase.io import write

    water = molecule("H2O")
    water.calc = EMT()
    water.get_potential_energy()
    path = tmp_path / "water.traj"
    write(path, water)
    for command in (["plot", str(path)], ["info", str(path)], ["render", str(path)]):
        assert main(command) == 2
        assert "was not written by aseleaf" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["water.traj"]


def test_render_draws_any_frame_and_refuses_bad_options_before_drawing(tmp_path, capsys):
    """aseleaf render: a PNG of the last frame (coloured by height, energy or overlaps), and
    every bad option exit 2 with nothing written."""
    import aseleaf

    at = aseleaf.strip(60, 8, "1 - y/40", period=50.0, start="analytic")
    traj = tmp_path / "leaf.traj"
    aseleaf.relax(at, fmax=1e-2, steps=200, trajectory=traj, progress=False)
    for color in ("height", "energy", "overlaps"):
        out = tmp_path / f"{color}.png"
        assert main(["render", str(traj), "-o", str(out), "--color-by", color,
                     "--tiles", "2", "--elev", "20"]) == 0
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["render", str(traj)]) == 0 and (tmp_path / "leaf.png").is_file()
    capsys.readouterr()
    before = sorted(p.name for p in tmp_path.iterdir())
    for bad, why in ((["--color-by", "bogus"], "color_by='bogus' is not known"),
                     (["-o", str(tmp_path / "x.jpg")], "unknown suffix '.jpg'"),
                     (["--tiles", "0"], "--tiles and --dpi must be"),
                     (["--frame", "99"], "99")):
        assert main(["render", str(traj), *bad]) == 2, bad
        assert why in capsys.readouterr().err
    assert main(["render", str(tmp_path / "nope.traj")]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == before


BIG = SMALL.replace("nx = 16", "nx = 200").replace("ny = 4", "ny = 40").replace(
    "steps = 100", "steps = 100000").replace("fmax = 1e-3", "fmax = 1e-12")


def test_ctrl_c_during_start_up_is_one_line_and_exit_130(tmp_path, capsys, monkeypatch):
    """KeyboardInterrupt while the sheet is built (or a kernel compiles, or the start shape is
    made) is the same one line and exit 130 as one during the run, and creates no folder."""
    import aseleaf.sheet
    from aseleaf.cli import EXIT_INTERRUPTED

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(aseleaf.sheet, "make_sheet", interrupted)
    cfg = _write(tmp_path, SMALL)
    assert main(["relax", str(cfg), "--out", str(tmp_path / "out")]) == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "aseleaf: stopped\n"
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("sig, after", [("SIGINT", 0.3), ("SIGTERM", 0.3),
                                        pytest.param("SIGINT", 1.0, marks=pytest.mark.slow),
                                        pytest.param("SIGTERM", 1.0, marks=pytest.mark.slow)])
def test_a_signal_at_start_up_is_one_line_and_exit_130(tmp_path, sig, after):
    """The command as a user runs it, signalled while it imports NumPy, ASE and Numba (0.3 s)
    or builds the 16,000-atom sheet and its start (1 s): never a traceback."""
    import signal
    import time
    from pathlib import Path

    script = Path(sys.executable).with_name("aseleaf")
    cmd = [str(script)] if script.exists() else [
        sys.executable, "-c", "import sys; from aseleaf.cli import main; sys.exit(main())"]
    cfg = _write(tmp_path, BIG)
    p = subprocess.Popen([*cmd, "relax", str(cfg), "--out", str(tmp_path / "o"), "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(after)
    p.send_signal(getattr(signal, sig))
    out, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "Traceback" not in err and all(line.startswith("aseleaf") for line in
                                          err.splitlines()), err
    if "aseleaf: stopped" in err:  # before the run's loop: that line and nothing else
        assert err.splitlines()[-1] in ("aseleaf: stopped", "aseleaf: stopped: SIGTERM")
    else:  # in the loop: stopped cleanly, its state written
        assert out.startswith("interrupted:")


@pytest.mark.parametrize("initial, words", [
    ("nope.traj", "no such trajectory file"), ("trunc.traj", "not a readable ASE trajectory"),
    ("small.traj", "'small.traj' holds 64 atoms; this sheet has 128 (16 × 4 × 2)")])
def test_a_bad_initial_trajectory_is_refused_before_the_run_folder_is_made(
        tmp_path, capsys, initial, words):
    import aseleaf

    small = aseleaf.strip(8, 4, "1", period=8.0)
    small.write(tmp_path / "small.traj")
    (tmp_path / "trunc.traj").write_bytes((tmp_path / "small.traj").read_bytes()[:300])
    cfg = _write(tmp_path, SMALL.replace('initial = "flat"', f'initial = "{initial}"'))
    assert main(["relax", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"aseleaf: error: invalid config: relax.initial = '{initial}'")
    assert words in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_a_run_stopped_while_its_start_is_made_leaves_no_folder(tmp_path, capsys, monkeypatch):
    from aseleaf.cli import EXIT_INTERRUPTED

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    import importlib

    # the module: the package's name aseleaf.relax is the function
    monkeypatch.setattr(importlib.import_module("aseleaf.relax"), "initial_positions",
                        interrupted)
    cfg = _write(tmp_path, SMALL)
    assert main(["relax", str(cfg), "--out", str(tmp_path / "out")]) == EXIT_INTERRUPTED
    assert capsys.readouterr().err.endswith("\naseleaf: stopped\n")  # after the start line
    assert not (tmp_path / "out").exists()
    (tmp_path / "kept").mkdir()  # a folder the user made is left, empty as it was
    assert main(["relax", str(cfg), "--out", str(tmp_path / "kept")]) == EXIT_INTERRUPTED
    assert list((tmp_path / "kept").iterdir()) == []


HUGE = SMALL.replace("nx = 16", "nx = 20000").replace("ny = 4", "ny = 2000").replace(
    "period = 15.0", "period = 20000.0")


def test_a_sheet_too_large_for_memory_is_refused_before_it_is_allocated(tmp_path, capsys,
                                                                         monkeypatch):
    import aseleaf.memory

    monkeypatch.setattr(aseleaf.memory, "available", lambda: 16 * 2**30)
    cfg = _write(tmp_path, HUGE)
    assert main(["relax", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    for words in ("20000 × 2000 × 2 = 80,000,000 atoms needs about 45.0 GiB",
                  "sheet 11.4 GiB, LeafLBFGS 33.5 GiB", "16.0 GiB is available",
                  "pass --force to try anyway"):
        assert words in err, err
    assert not (tmp_path / "out").exists()
    # --force goes ahead: the small sheet with too little memory said to be there
    monkeypatch.setattr(aseleaf.memory, "available", lambda: 2**20)
    cfg = _write(tmp_path, SMALL)
    assert main(["relax", str(cfg), "--out", str(tmp_path / "out")]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert main(["relax", str(cfg), "--out", str(tmp_path / "out"), "--force",
                 "--quiet"]) == EXIT_NOT_CONVERGED


@pytest.mark.slow
@pytest.mark.parametrize("optimizer", ["FIRE", "LeafLBFGS"])
def test_the_memory_estimate_is_near_the_measured_peak(tmp_path, optimizer):
    """Peak resident memory of a fresh process relaxing 400,000 atoms for 12 steps, against
    aseleaf.memory.estimate (measured: within 2-7 % at 1,000,000 atoms)."""
    code = f"""
import aseleaf
at = aseleaf.strip(500, 400, "1 - y/1e5", period=500.0)
aseleaf.relax(at, fmax=1e-12, steps=12, optimizer={optimizer!r}, initial="flat",
              progress=False, handle_signals=False, trajectory={str(tmp_path / 'm.traj')!r})
hwm = [line for line in open("/proc/self/status") if line.startswith("VmHWM:")][0]
print(int(hwm.split()[1]) * 1024)  # ru_maxrss would carry pytest's own peak over the exec
"""
    from aseleaf.memory import estimate

    warm = (f"import aseleaf; from aseleaf.warmup import compile_kernels; compile_kernels("
            f"aseleaf.strip(20, 4, '1 - y/1e5', period=20.0), {optimizer!r}, False, aseleaf.relax)")
    subprocess.run([sys.executable, "-c", warm], check=True, timeout=300)  # compiling: +34 %
    peak = int(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True, timeout=300).stdout.split()[-1])
    assert estimate(400_000, [optimizer], False)["total"] == pytest.approx(peak, rel=0.2)
