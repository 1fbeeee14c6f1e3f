"""aseleaf.plots, and the Membrane_setup run behind its figure: images written and non-empty."""

import dataclasses
import sys

import numpy as np
import pytest
from scripts import load_script

import aseleaf
from aseleaf import plots
from aseleaf.errors import InputError


@pytest.fixture(scope="module")
def rippled():
    """A small strip whose edge is compressed, relaxed a little: it ripples."""
    at = aseleaf.strip(40, 8, "1 - y/15", period=34.0, origin="edge", noise=0.05)
    aseleaf.relax(at, fmax=1e-3, steps=300, progress=False)
    return at


def test_render_sheet_png_and_pdf(tmp_path, rippled, is_picture):
    assert np.ptp(rippled.positions[:, 2]) > 0.5  # something to see
    png = plots.render_sheet(rippled, tmp_path / "sheet.png", color_by="height")
    assert is_picture(png)
    pdf = plots.render_sheet(rippled, tmp_path / "sheet.pdf", color_by="energy", elev=20,
                             azim=-100, vmin=0.0, vmax=0.01)
    assert pdf.read_bytes()[:5] == b"%PDF-"


@pytest.mark.slow
def test_render_sheet_shading_shows_the_ripples(tmp_path, rippled, is_picture):
    """Colour by a constant: only the lighting varies, and it must vary (ripples visible)."""
    flat = aseleaf.strip(40, 8, "1", period=40.0, origin="edge", noise=0.0)
    const = np.ones(len(rippled))
    lit = plots.render_sheet(rippled, tmp_path / "lit.png", color_by=const, colorbar=False)
    plain = plots.render_sheet(flat, tmp_path / "plain.png", color_by=np.ones(len(flat)),
                               colorbar=False)
    assert is_picture(lit, min_colours=30)
    assert not is_picture(plain, min_colours=30)


def test_render_into_axes_and_bad_targets(tmp_path, rippled):
    fig = plots.new_figure()
    ax = fig.add_subplot(projection="3d")
    assert plots.render_sheet(rippled, ax) is ax
    with pytest.raises(InputError, match="3-D Axes"):
        plots.render_sheet(rippled, fig.add_subplot())
    with pytest.raises(InputError, match=r"'\.jpeg'.*\.png, \.pdf"):
        plots.render_sheet(rippled, tmp_path / "sheet.jpeg")


def test_render_in_another_frame(tmp_path):
    """Fig. trumpet's view: the sheet drawn in a rotated frame, with its own colour-bar label."""
    at = aseleaf.cylinder(24, 4, "1", noise=0)
    basis_33 = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # columns: new axes
    origin_3 = np.array([1.0, 2.0, 3.0])
    verts_v3, faces_f3, value_f = plots.sheet_surface(at, "height", frame=(origin_3, basis_33))
    np.testing.assert_allclose(verts_v3, (plots.mesh.vertices(at) - origin_3) @ basis_33)
    assert len(faces_f3) == len(value_f) == 2 * 24 * 3
    fig = plots.new_figure()
    ax = fig.add_subplot(projection="3d")
    plots.render_sheet(at, ax, color_by=at.positions[:, 2], frame=(origin_3, basis_33),
                       label="height along the axis / a")
    assert fig.axes[-1].get_ylabel() == "height along the axis / a"
    assert ax.get_xlim()[1] - ax.get_xlim()[0] == pytest.approx(np.ptp(verts_v3[:, 0]))
    with pytest.raises(InputError, match="frame must be"):
        plots.render_sheet(at, tmp_path / "bad.png", frame=(np.zeros(2), basis_33))


@pytest.mark.parametrize("horizontal", ["x", "y"])
def test_material_plane(tmp_path, rippled, horizontal, is_picture):
    fig = plots.new_figure()
    ax = fig.add_subplot()
    art = plots.material_plane(rippled, ax, color_by="energy", horizontal=horizontal)
    np.testing.assert_allclose(art.get_array().min(), plots.mesh.vertex_values(
        rippled, rippled.get_potential_energies()).min())
    width = 40.5 if horizontal == "x" else 7 * np.sqrt(3) / 2  # unrolled: 41 columns, offset rows
    assert ax.dataLim.width == pytest.approx(width, rel=1e-9)
    assert is_picture(plots.save(fig, tmp_path / "plane.png"))
    with pytest.raises(InputError, match="horizontal"):
        plots.material_plane(rippled, ax, horizontal="z")


@pytest.mark.slow
def test_convergence_plot_of_a_relaxation(tmp_path, is_picture):
    at = aseleaf.strip(16, 4, "1 - y/20", period=15.0, noise=0.02)
    traj = tmp_path / "leaf.traj"
    r = aseleaf.relax(at, fmax=1e-4, steps=80, trajectory=traj, traj_interval=5, progress=False)
    data = plots.read_convergence(traj)
    assert data["xlabel"] == "optimizer step"
    assert data["step"][-1] == r.steps and len(data["step"]) == 1 + r.steps // 5 + (
        r.steps % 5 != 0)
    assert data["energy"][-1] == pytest.approx(r.energy, rel=1e-12)
    assert data["fmax"][-1] == pytest.approx(r.fmax, rel=1e-12)
    assert data["energy"][-1] < data["energy"][0]
    out = plots.convergence(traj, tmp_path / "convergence.png")
    assert is_picture(out)
    assert plots.convergence(traj, tmp_path / "convergence.pdf").stat().st_size > 1000


def test_convergence_plot_reads_every_step_from_the_run_checkpoint(tmp_path):
    """Beside a checkpointed run's trajectory, the checkpoint's history gives every step."""
    at = aseleaf.strip(16, 4, "1 - y/20", period=15.0, noise=0.02)
    traj, ck = tmp_path / "leaf.traj", tmp_path / "checkpoint.npz"
    r = aseleaf.relax(at, fmax=1e-9, steps=40, trajectory=traj, traj_interval=20,
                      checkpoint=ck, progress=False)
    data = plots.read_convergence(traj)
    assert data["source"] == str(ck)
    np.testing.assert_array_equal(data["step"], np.arange(41))
    np.testing.assert_allclose(data["energy"], [row[1] for row in r.history], rtol=0)
    assert data["energy"][-1] == pytest.approx(r.energy, rel=1e-12)
    assert data["fmax"][-1] == pytest.approx(r.fmax, rel=1e-12)
    (tmp_path / "alone").mkdir()  # without its checkpoint: the frames, steps 0, 20, 40
    frames = plots.read_convergence(traj.rename(tmp_path / "alone" / "leaf.traj"))
    assert frames["source"].endswith("alone/leaf.traj")
    np.testing.assert_array_equal(frames["step"], [0, 20, 40])


def test_convergence_needs_energies(tmp_path):
    from ase.io import write

    bare = aseleaf.strip(8, 3, "1")
    bare.calc = None
    write(tmp_path / "bare.traj", bare)
    with pytest.raises(InputError, match="no energy and forces"):
        plots.convergence(tmp_path / "bare.traj", tmp_path / "c.png")
    with pytest.raises(InputError, match="no such trajectory"):
        plots.convergence(tmp_path / "missing.traj", tmp_path / "c.png")



@pytest.mark.parametrize("start, stages", [
    ("ramp", [1, 2]), pytest.param("waves", [2], marks=pytest.mark.slow)])
def test_membrane_setup_resumes_where_it_stopped(tmp_path, monkeypatch, start, stages):
    """A run stopped mid-stage resumes from the stage's checkpoint to the same end state.

    FIRE's state (velocities, time step) is in the checkpoint, so the resumed
    run follows the uninterrupted one step for step.
    """
    from aseleaf import checkpoint
    from aseleaf.figures import membrane_setup as ms

    setup = dataclasses.replace(ms.TINY, fmax=1e-9, start=start)
    whole, state = ms.run(tmp_path / "whole", setup)
    # the ramp: stage 1, then the final stage 2; waves: the final stage only
    assert state["steps"] == 40 + 20 * (len(stages) - 1) and state["done"]
    assert [h["stage"] for h in state["history"]] == stages
    assert [row[0] for row in state["log"]][-1] == state["steps"]

    relax_module = sys.modules["aseleaf.relax"]  # what aseleaf.stages.run_stages calls
    real_relax = relax_module.relax

    def dying_relax(atoms, **kwargs):  # killed after step 10 of the final stage
        if kwargs["checkpoint"].name == "Membrane_setup.npz":
            real_relax(atoms, **{**kwargs, "steps": 10})
            raise KeyboardInterrupt
        return real_relax(atoms, **kwargs)

    monkeypatch.setattr(relax_module, "relax", dying_relax)
    with pytest.raises(KeyboardInterrupt):
        ms.run(tmp_path / "cut", setup)
    monkeypatch.setattr(relax_module, "relax", real_relax)
    saved = checkpoint.load(tmp_path / "cut" / "Membrane_setup.npz")
    assert saved["step"] == 10
    resumed, state2 = ms.run(tmp_path / "cut", setup)
    assert state2["resumed"] and state2["steps"] == state["steps"]
    np.testing.assert_allclose(resumed.positions, whole.positions, atol=1e-10)
    assert resumed.cell[0, 0] == pytest.approx(setup.period)
    # a finished run is not run again; another setup in the same folder is refused
    again, state3 = ms.run(tmp_path / "cut", setup)
    assert state3["steps"] == state["steps"]
    np.testing.assert_array_equal(again.positions, resumed.positions)
    with pytest.raises(InputError, match="the run changed"):
        ms.run(tmp_path / "cut", dataclasses.replace(setup, seed=3))


def test_membrane_setup_wave_start_folds_each_term_into_its_generation():
    """The default start: rows at rest length, m = 6 waves at the edge, 2 deep in the sheet."""
    from aseleaf.figures import membrane_setup as ms

    setup = ms.FULL
    assert setup.start == "waves" and setup.first_stage == setup.stages
    assert setup.wave_modes() == [(6, 0.7, 12.0), (2, 0.3, 36.0)]
    with pytest.raises(InputError, match="start must be"):
        ms.Setup(start="crumple")
    with pytest.raises(InputError, match="wave numbers"):
        ms.Setup(waves=(9,))


def test_membrane_setup_schedule_ends_at_the_paper_metric():
    from aseleaf.figures import membrane_setup as ms

    full = ms.FULL
    assert (full.nx, full.ny) == (600, 60)
    s, period = full.stage(full.stages)
    assert s == 1.0 and period == pytest.approx(600 * full.sqrt_gxx_far)
    m = full.metric(1.0)
    y = np.array([0.0, 10.0, full.y_far])
    np.testing.assert_allclose(m.sqrt_gxx(y), 0.7 * np.exp(-y / 12) + 0.3 * np.exp(-y / 36))
    assert full.ratio == pytest.approx(1 / (0.7 * np.exp(-full.y_far / 12)
                                            + 0.3 * np.exp(-full.y_far / 36)))
    # every stage keeps the far side at its rest length and the edge at √g = 1
    for k in range(1, full.stages + 1):
        s, period = full.stage(k)
        mk = full.metric(s)
        assert mk.sqrt_gxx(0.0) == pytest.approx(1.0)
        assert period == pytest.approx(full.nx * mk.sqrt_gxx(full.y_far))
    ratios = [full.nx / full.stage(k)[1] for k in range(1, full.stages + 1)]
    assert np.all(np.diff(ratios) > 0) and ratios[-1] == pytest.approx(full.ratio)


def test_membrane_setup_stops_on_a_signal_and_resumes(tmp_path, monkeypatch):
    """A relax stopped by SIGINT/SIGTERM (result.interrupted) ends the run, state saved."""
    import dataclasses

    from aseleaf.figures import membrane_setup as ms

    setup = dataclasses.replace(ms.TINY, fmax=1e-9, start="ramp")
    relax_module = sys.modules["aseleaf.relax"]  # what aseleaf.stages.run_stages calls
    real_relax = relax_module.relax
    calls = {"n": 0}

    def signalled_relax(*args, **kwargs):
        calls["n"] += 1
        r = real_relax(*args, **kwargs)
        return dataclasses.replace(r, interrupted=True) if calls["n"] == 1 else r

    monkeypatch.setattr(relax_module, "relax", signalled_relax)
    with pytest.raises(KeyboardInterrupt, match="saved at step 20"):
        ms.run(tmp_path, setup)
    assert calls["n"] == 1  # no second stage after the signal
    monkeypatch.setattr(relax_module, "relax", real_relax)
    _, state = ms.run(tmp_path, setup)
    assert state["done"] and state["steps"] == 60


@pytest.mark.slow
def test_membrane_generations_example_compares_starts(tmp_path, is_picture):
    """examples/membrane_generations.py --quick: one row per start, energies, the plot."""
    import csv

    example = load_script("examples/membrane_generations.py")
    example.main(["--out", str(tmp_path), "--quick", "--waves", "3,1", "1,1"])
    rows = list(csv.DictReader(open(tmp_path / "generations.csv")))
    assert [r["name"] for r in rows] == ["waves_3_1", "waves_1_1", "ramp"]
    assert all(np.isfinite(float(r["energy"])) and float(r["energy"]) > 0 for r in rows)
    assert rows[-1]["m_fast"] == "" and rows[0]["m_fast"] == "3"
    assert is_picture(tmp_path / "generations.png")
    with pytest.raises(SystemExit):
        example.main(["--out", str(tmp_path), "--waves", "9"])


@pytest.mark.slow
def test_contact_generations_example(tmp_path, is_picture, capsys):
    """examples/contact_generations.py: both sheets' energies and overlaps, the CSV, and by
    default each sheet's two largest modes at the edge in the plot."""
    import csv

    example = load_script("examples/contact_generations.py")
    trajs = []
    for contact, modes in ((None, [(3, 0.7, 4.0), (1, 0.3, 8.0)]), (True, [(2, 0.7, 4.0)])):
        at = aseleaf.strip(48, 8, "0.7*exp(-y/4) + 0.3*exp(-y/8)", period=8.0, origin="edge",
                           start="waves", modes=modes, contact=contact)
        trajs.append(str(tmp_path / f"{contact}.traj"))
        aseleaf.relax(at, steps=5, trajectory=trajs[-1], progress=False)
    example.main([*trajs, "--png", str(tmp_path / "g.png"), "--csv", str(tmp_path / "g.csv")])
    out = capsys.readouterr().out
    assert "without contact: E = " in out and "with contact: E = " in out
    rows = list(csv.DictReader(open(tmp_path / "g.csv")))
    assert {r["sheet"] for r in rows} == {"without contact", "with contact"}
    assert len(rows) == 2 * 8 and all(float(r["m3"]) >= 0 for r in rows)
    assert is_picture(tmp_path / "g.png")
    edge = {r["sheet"]: r for r in rows if float(r["y"]) == min(float(q["y"]) for q in rows)}
    top = {m for r in edge.values()
           for m in sorted(range(1, 9), key=lambda m: float(r[f"m{m}"]))[-2:]}
    assert f"plotted modes {', '.join(map(str, sorted(top)))} ->" in out
    with pytest.raises(SystemExit):
        example.main([*trajs, "--modes", "9"])


def test_quick_note_says_when_a_relaxation_stopped_early():
    assert plots.quick_note(True, 6.7e-3, False) == "quick: fmax 6.7e-03, not converged"
    assert plots.quick_note(False, 2e-3, False) == "fmax 2.0e-03, not converged"
    assert plots.quick_note(True, 1e-5, True) == ""
    # a quick run that met only its own looser fmax is not the figure's converged result
    assert plots.quick_note(True, 9e-3, True, target=1e-4) == "quick: fmax 9.0e-03, not converged"
    assert plots.quick_note(False, 9e-5, True, target=1e-4) == ""


def test_sweep_plot_axes_have_names_units_and_integer_ticks_for_counts(tmp_path, monkeypatch,
                                                                       is_picture):
    figures = []
    save = plots.save
    monkeypatch.setattr(plots, "save", lambda fig, path, dpi=150: figures.append(fig)
                        or save(fig, path, dpi))
    table = [{"by": None, "x": nx, "mean": m, "min": m - 0.5, "max": m + 0.5, "std": 0.3, "n": 3}
             for nx, m in ((96, 3.3), (112, 4.0), (128, 5.7))]
    assert is_picture(plots.sweep(table, tmp_path / "r.png", x="sheet_nx", y="shallow_ripples"))
    ax = figures[0].axes[0]
    assert ax.get_xlabel() == "nx, atoms along x"
    assert ax.get_ylabel() == "ripples around the rim, at stage shallow"
    for ticks in (ax.get_xticks(), ax.get_yticks()):
        assert len(ticks) > 1 and np.allclose(ticks, np.round(ticks))
    assert plots.axis_label("energy") == (r"energy E / $\mathcal{K}a^3$", False)
    assert plots.axis_label("metric_R") == ("metric R / a", False)
    assert plots.axis_label("bound")[0].startswith("Gauss–Bonnet bound")
    assert plots.axis_label("deep_fmax") == (r"largest force fmax / $\mathcal{K}a^2$, at stage "
                                             "deep", False)
    assert plots.axis_label("made_up") == ("made_up", False)
