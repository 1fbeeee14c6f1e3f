"""Flowers (Sec. II): the Gauss–Bonnet bound Eq. `G-B6`, Gauss–Bonnet on meshes, ripples."""

import math

import numpy as np
import pytest

import aseleaf
from aseleaf import flower as F
from aseleaf import mesh
from aseleaf import metric as M
from aseleaf.errors import InputError
from aseleaf.lattice import LAYER_GAP, ROW

R_FIG2 = 300 / (2 * math.pi)


def revolution_grid(nx, r_j, z_j):
    """Mid-surface grid (ny, nx, 3) of a surface of revolution about z, on the lattice's rows."""
    j = np.arange(len(r_j))[:, None]
    phi_ji = 2 * np.pi * (np.arange(nx)[None, :] + 0.5 * (j % 2)) / nx
    r_ji = np.broadcast_to(np.asarray(r_j, dtype=float)[:, None], phi_ji.shape)
    z_ji = np.broadcast_to(np.asarray(z_j, dtype=float)[:, None], phi_ji.shape)
    return np.stack([r_ji * np.cos(phi_ji), r_ji * np.sin(phi_ji), z_ji], axis=-1)


# --- the bound, Eq. G-B6 -----------------------------------------------------------------------
def test_bound_of_the_fig2_metrics():
    assert F.gauss_bonnet_bound(M.Inverse(2 * math.pi / 300), R_FIG2) == pytest.approx(1, 1e-12)
    assert F.gauss_bonnet_bound(M.Inverse(0.5), R_FIG2) == pytest.approx(23.873, abs=5e-4)
    # the same from an expression (finite differences) and from a metric's dict
    assert F.gauss_bonnet_bound(M.parse("1/(1 + y/2)"), R_FIG2) == pytest.approx(23.8732415, 1e-8)
    assert F.gauss_bonnet_bound({"kind": "inverse", "k": 0.5}, R_FIG2) == pytest.approx(23.873,
                                                                                         1e-4)
    # the bound is taken at the rim: a linear metric has the same slope everywhere
    assert F.gauss_bonnet_bound(M.Linear(1.0, R=10.0), 5.0, y=3.0) == pytest.approx(0.5)


def test_bound_refuses_bad_input():
    with pytest.raises(InputError, match="R_inf must be a positive"):
        F.gauss_bonnet_bound(M.Inverse(0.5), -1.0)
    with pytest.raises(InputError, match="depends on x"):
        F.gauss_bonnet_bound(M.parse("1 + 0.1*sin(x)*y"), 10.0)
    with pytest.raises(InputError, match="√g_xx\\(y\\)"):
        F.gauss_bonnet_bound(M.Tensor(gxx="1", gxy="0.1", gyy="1"), 10.0)


def test_axisymmetric_profile_exists_only_up_to_the_bound():
    y_j = np.arange(10) * ROW
    r_j, z_j = F.axisymmetric_profile(M.Inverse(0.05), 10.0, y_j)  # bound 0.5
    np.testing.assert_allclose(r_j, 10.0 / (1 + 0.05 * y_j))
    # meridians are unstretched: each row step has length Δy
    np.testing.assert_allclose(np.hypot(np.diff(r_j), np.diff(z_j)), ROW, rtol=1e-4)
    with pytest.raises(InputError, match="no axisymmetric embedding"):
        F.axisymmetric_profile(M.Inverse(0.11), 10.0, y_j)  # bound 1.1


# --- Gauss–Bonnet on analytic meshes ----------------------------------------------------------
def test_gauss_bonnet_on_a_cylinder_and_a_flat_annulus():
    nx, ny = 48, 9
    y_j = np.arange(ny) * ROW
    cyl = F.gauss_bonnet(revolution_grid(nx, np.full(ny, 8.0), y_j))
    assert abs(cyl.K_total) < 1e-9 and abs(cyl.kg_rim) < 1e-9 and abs(cyl.kg_far) < 1e-9
    ann = F.gauss_bonnet(revolution_grid(nx, 20.0 - y_j, np.zeros(ny)))
    assert abs(ann.K_total) < 1e-9
    assert ann.kg_rim == pytest.approx(2 * math.pi, abs=1e-9)   # outer circle
    assert ann.kg_far == pytest.approx(-2 * math.pi, abs=1e-9)  # inner circle
    # a cone: K = 0 inside, ∮κ_g = ±2π sin(half-angle) on the two circles
    s = 0.6
    cone = F.gauss_bonnet(revolution_grid(nx, 20.0 - s * y_j, math.sqrt(1 - s * s) * y_j))
    assert abs(cone.K_total) < 5e-3  # its staggered rows make the polyhedron slightly bent
    assert cone.kg_rim == pytest.approx(2 * math.pi * s, rel=2e-3)
    assert cone.kg_far == pytest.approx(-2 * math.pi * s, rel=2e-3)


def test_gauss_bonnet_on_the_exact_trumpet_matches_the_metric():
    """The surface of revolution with √g_xx = 1/(1 + ky), bound 0.8: Eqs. G-B3–G-B5."""
    nx, ny, k = 120, 30, 0.8 / (120 / (2 * math.pi))
    R_inf = nx / (2 * math.pi)
    y_j = np.arange(ny) * ROW
    metric = M.Inverse(k)
    gb = F.gauss_bonnet(revolution_grid(nx, *F.axisymmetric_profile(metric, R_inf, y_j)),
                        metric, R_inf, y_j)
    assert abs(gb.residual) < 1e-9  # ∫K dA + ∮_rim κ_g ds + ∮_far κ_g ds = 0 (an annulus)
    assert gb.K_total == pytest.approx(gb.K_metric, rel=5e-3)
    assert gb.kg_rim == pytest.approx(gb.kg_rim_metric, rel=5e-3)
    assert gb.kg_far == pytest.approx(gb.kg_far_metric, rel=5e-3)
    assert gb.K_total < 0  # a trumpet is saddle-shaped


def test_grid_shape_is_checked():
    with pytest.raises(InputError, match="shape"):
        F.gauss_bonnet(np.zeros((1, 10, 3)))
    with pytest.raises(InputError, match="geometry"):
        F.gauss_bonnet(aseleaf.strip(10, 4, M.Inverse(0.01)))


# --- ripples on synthetic rims ------------------------------------------------------------------
@pytest.mark.parametrize("n", [2, 5, 22, 40])
@pytest.mark.parametrize("direction", ["height", "radius"])
def test_ripples_of_a_noisy_cosine_rim(n, direction):
    rng = np.random.default_rng(n)
    nx, R, A = 300, 47.7, 0.5
    phi_r = 2 * np.pi * np.arange(nx) / nx
    wave_r = A * np.cos(n * phi_r + 0.3) + 0.1 * A * rng.standard_normal(nx)
    r_r = R + (wave_r if direction == "radius" else 0.0)
    z_r = wave_r if direction == "height" else np.zeros(nx)
    # tilt the rim a little: a rigid tilt is not a ripple
    z_r = z_r + 0.02 * R * np.cos(phi_r)
    rim_r3 = np.column_stack([r_r * np.cos(phi_r), r_r * np.sin(phi_r), z_r])
    assert F.ripples(rim_r3) == n


def test_flat_and_tilted_rims_have_no_ripples():
    rng = np.random.default_rng(1)
    phi_r = 2 * np.pi * np.arange(200) / 200
    rim_r3 = np.column_stack([30 * np.cos(phi_r), 30 * np.sin(phi_r),
                              0.3 * np.sin(phi_r) + 0.005 * rng.standard_normal(200)])
    assert F.ripples(rim_r3) == 0
    # ...but the same noise counts once it is above the threshold
    assert F.ripples(rim_r3, threshold=1e-4) > 0


def test_count_waves_rejects_bad_input():
    with pytest.raises(InputError, match="equal length"):
        F.count_waves(np.zeros(10), np.zeros(9))
    with pytest.raises(InputError, match="hysteresis"):
        F.count_waves(np.linspace(0, 6, 10), np.zeros(10), hysteresis=1.5)


# --- relaxed cylinders --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def at_the_bound():
    """nx = 60 (R∞ = 9.55), √g_xx = 1/(1 + 2πy/60): bound 1, Fig. trumpet (a) scaled down."""
    at = aseleaf.cylinder(60, 10, M.Inverse(2 * math.pi / 60), noise=1e-2)
    r = aseleaf.relax(at, fmax=1e-3, steps=5000, progress=False)
    assert r.converged
    return at


@pytest.fixture(scope="module")
def above_the_bound():
    """nx = 60, √g_xx = 1/(1 + y/2): bound 4.8."""
    at = aseleaf.cylinder(60, 10, M.Inverse(0.5), noise=1e-2)
    r = aseleaf.relax(at, fmax=1e-3, steps=8000, progress=False)
    assert r.converged
    return at


@pytest.mark.slow
def test_at_the_bound_the_cylinder_stays_axisymmetric_with_a_planar_rim(at_the_bound):
    d = F.diagnose(at_the_bound)
    assert d["bound"] == pytest.approx(1.0, 1e-5)
    assert d["ripples"] == 0
    assert d["amplitude"] < 0.01
    assert d["rim_planarity"]["planar"]
    assert d["rim_planarity"]["height_ptp"] < 0.01
    assert d["rim_planarity"]["tilt_deg"] < 0.1
    assert d["rim_planarity"]["splay"] > 0.5  # the rim has flared out


@pytest.mark.slow
def test_above_the_bound_the_rim_ripples(above_the_bound):
    d = F.diagnose(above_the_bound)
    assert d["bound"] == pytest.approx(4.775, abs=1e-3)
    assert d["ripples"] > 0
    assert d["amplitude"] > 0.5
    assert not d["rim_planarity"]["planar"]


@pytest.mark.slow
def test_gauss_bonnet_on_relaxed_meshes(at_the_bound, above_the_bound):
    """The annulus identity holds to 1e-9; the buckled sheet realises its metric's ∫K dA to 20%."""
    for at in (at_the_bound, above_the_bound):
        gb = F.gauss_bonnet(at)
        assert abs(gb.residual) < 1e-9
        assert gb.K_total < 0
    gb = F.gauss_bonnet(above_the_bound)
    assert gb.K_total == pytest.approx(gb.K_metric, rel=0.2)
    assert gb.kg_rim > 2 * math.pi  # no axisymmetric rim could carry this much (Eq. G-B2)


def test_mid_surface_of_a_three_layer_cylinder():
    at = aseleaf.cylinder(24, 4, M.Inverse(0.01), layers=3, noise=0)
    grid_ji3, y_j = F.mid_surface(at)
    assert grid_ji3.shape == (4, 24, 3)
    np.testing.assert_allclose(np.diff(y_j), ROW)
    # started on the cylinder of radius R∞, the mid-surface lies on it
    np.testing.assert_allclose(np.hypot(grid_ji3[..., 0], grid_ji3[..., 1]), 24 / (2 * math.pi),
                               atol=1e-12)


def test_mesh_uses_the_lattice_triangles_with_outward_normals():
    nx, ny = 12, 5
    at = aseleaf.cylinder(nx, ny, M.Inverse(0.01), noise=0)
    lat = at.calc.lattice
    layer0 = (lat.layer_i[lat.i_b] == 0) & (lat.layer_i[lat.j_b] == 0)
    bonds = {frozenset(p) for p in zip(lat.i_b[layer0], lat.j_b[layer0], strict=True)}
    faces_t3 = mesh.faces(nx, ny, closed_seam=True)
    assert len(faces_t3) == 2 * nx * (ny - 1)
    edges = {frozenset((int(f[a]), int(f[b]))) for f in faces_t3 for a, b in ((0, 1), (1, 2),
                                                                              (2, 0))}
    assert edges == bonds  # layer 0 is numbered like the grid: atom j·nx + i
    grid_ji3, _ = F.mid_surface(at)
    v = grid_ji3.reshape(-1, 3)
    n_t3 = np.cross(v[faces_t3[:, 1]] - v[faces_t3[:, 0]], v[faces_t3[:, 2]] - v[faces_t3[:, 0]])
    centre_t3 = v[faces_t3].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", n_t3[:, :2], centre_t3[:, :2]) > 0)


def test_gauss_bonnet_sums_come_from_mesh_faces_of_the_cylinder(at_the_bound):
    """One mesh path: flower's sums are angle defects on mesh.faces and mesh.vertices."""
    nx, ny, _, _, closed_seam = mesh.grid_shape(at_the_bound)
    assert closed_seam
    faces_f3 = mesh.faces(nx, ny, closed_seam=True)
    grid_ji3, y_j = F.mid_surface(at_the_bound)
    np.testing.assert_array_equal(grid_ji3.reshape(-1, 3), mesh.vertices(at_the_bound))
    np.testing.assert_array_equal(y_j, mesh.vertices(at_the_bound, material=True)
                                  .reshape(ny, nx, 3)[:, 0, 1])
    theta_ji = F.angle_sums(mesh.vertices(at_the_bound), faces_f3).reshape(ny, nx)
    gb = F.gauss_bonnet(at_the_bound)
    assert gb.K_total == pytest.approx((2 * math.pi - theta_ji[1:-1]).sum(), abs=1e-12)
    assert gb.kg_rim == pytest.approx((math.pi - theta_ji[0]).sum(), abs=1e-12)
    assert gb.kg_far == pytest.approx((math.pi - theta_ji[-1]).sum(), abs=1e-12)
    # on the analytic cylinder the same faces close up flat: no curvature anywhere
    flat = F.gauss_bonnet(revolution_grid(nx, np.full(ny, nx / (2 * math.pi)), y_j))
    assert abs(flat.K_total) < 1e-9 and abs(flat.kg_rim) < 1e-9 and abs(flat.kg_far) < 1e-9
    # normals x̂ × ŷ: outward on the started cylinder, as mesh's counter-clockwise faces say
    start = aseleaf.cylinder(nx, ny, M.Inverse(0.01), noise=0)
    v_v3 = mesh.vertices(start)
    n_f3 = np.cross(v_v3[faces_f3[:, 1]] - v_v3[faces_f3[:, 0]],
                    v_v3[faces_f3[:, 2]] - v_v3[faces_f3[:, 0]])
    assert np.all(np.einsum("ij,ij->i", n_f3[:, :2], v_v3[faces_f3].mean(axis=1)[:, :2]) > 0)
    rim = F.rim_curve(start)
    assert np.all(np.einsum("ij,ij->i", rim.normal_r3[:, :2], rim.points_r3[:, :2]) > 0)


# --- the tapered start --------------------------------------------------------------------------
@pytest.mark.parametrize("k_R", [0.3, 0.7, 1.0])
def test_taper_start_is_the_axisymmetric_embedding_below_the_bound(k_R):
    """R∞k ≤ 1: every row starts at its rest radius R∞√g_xx(y), on a unit-speed meridian."""
    from aseleaf.starts import taper_profile

    nx, ny = 60, 12
    R_inf = nx / (2 * math.pi)
    metric = M.Inverse(k_R / R_inf)
    at = aseleaf.cylinder(nx, ny, metric, start="taper", noise=0)
    p = taper_profile(at.calc.lattice)
    np.testing.assert_allclose(p["r0"], R_inf * metric.sqrt_gxx(p["y"]), rtol=1e-9)  # y to 1e-9
    np.testing.assert_allclose(p["r"], p["r0"], rtol=1e-12)
    assert (np.abs(np.diff(p["r"])) <= np.diff(p["y"]) * (1 + 1e-9)).all()  # no clipping
    np.testing.assert_allclose(np.hypot(np.diff(p["r"]), np.diff(p["z"])), np.diff(p["y"]))
    # the atoms: axisymmetric, and off their row's circle only by the layers' normal offset
    layer = at.get_tags()
    for t in range(2):
        r_ji = np.hypot(*at.positions[layer == t][:, :2].T).reshape(ny, nx)
        assert np.ptp(r_ji, axis=1).max() < 1e-9
    # stretched only by bending: the layers sit ±t/2 off the mid-surface
    at.get_potential_energy()
    assert at.calc.max_stretch() < 1 + 0.5 * LAYER_GAP / p["r"].min() + 1e-3


@pytest.mark.slow
def test_taper_start_far_above_the_bound_is_compressed_not_stretched():
    """R∞k = 23.9 (Fig. trumpet b): r(y) ≤ R∞√g_xx(y), |dr/dy| ≤ 1; a long sheet can start."""
    from aseleaf.starts import taper_profile

    nx, ny = 300, 60
    metric = M.Inverse(0.5)
    R_inf = nx / (2 * math.pi)
    at = aseleaf.cylinder(nx, ny, metric, start="taper", noise=0)
    p = taper_profile(at.calc.lattice)
    assert (p["r"] <= p["r0"] * (1 + 1e-12)).all()
    assert (np.abs(np.diff(p["r"])) <= np.diff(p["y"]) * (1 + 1e-9)).all()
    # the rim: min over y of R∞√g_xx(y) + y, 17.5 for 1/(1 + y/2) at R∞ = 47.7
    y = np.linspace(0, 60, 60001)
    assert p["r"][0] == pytest.approx((R_inf * metric.sqrt_gxx(y) + y).min(), abs=1e-3)
    assert p["r"][0] == pytest.approx(17.54, abs=0.01)
    at.get_potential_energy()
    assert at.calc.max_stretch() < 1.3
    cyl = aseleaf.cylinder(nx, ny, metric, noise=0)
    cyl.get_potential_energy()
    assert cyl.calc.max_stretch() > 10  # why the cylinder start cannot take this sheet


def test_taper_start_rejects_strips_and_unknown_starts():
    from aseleaf.starts import taper

    with pytest.raises(InputError, match="valid starts are flat, analytic, taper, waves"):
        aseleaf.cylinder(12, 3, "1", start="cone")
    with pytest.raises(InputError, match="called 'flat'"):
        aseleaf.cylinder(12, 3, "1", start="cylinder")
    at = aseleaf.strip(12, 3, "1", period=12)
    with pytest.raises(InputError, match="for cylinders"):
        taper(at)
    with pytest.raises(InputError, match="'taper' start is for cylinders.*starts for it: flat"):
        aseleaf.strip(12, 3, "1", start="taper")


@pytest.mark.slow
def test_buckle_history_follows_the_relaxation():
    """Frames every 100 steps across both stages; the last row is the end state."""
    at = aseleaf.cylinder(48, 8, M.Inverse(0.4), noise=1e-2, start="taper")
    b = F.buckle(at, stages=(("FIRE", 1e-3, 300), ("LBFGS", 1e-3, 200)), every=100)
    steps = [h["step"] for h in b.history]
    assert steps[0] == 0 and np.all(np.diff(steps) > 0) and steps[-1] == b.steps
    assert b.history[-1]["fmax"] == pytest.approx(b.stages[-1]["fmax"], rel=1e-9)
    assert b.history[-1]["energy"] == pytest.approx(b.stages[-1]["energy"], rel=1e-12)
    assert b.history[-1]["ripples"] == b.stages[-1]["ripples"] == F.ripples(at)
    assert b.history[0]["fmax"] > b.history[-1]["fmax"]


def test_buckle_stops_on_a_signal(monkeypatch):
    import dataclasses
    import sys

    R = sys.modules["aseleaf.relax"]  # the module: aseleaf.relax is also the function
    real_relax = R.relax
    monkeypatch.setattr(R, "relax", lambda *a, **k: dataclasses.replace(real_relax(*a, **k),
                                                                         interrupted=True))
    at = aseleaf.cylinder(24, 4, M.Inverse(0.2), noise=1e-2, start="taper")
    with pytest.raises(KeyboardInterrupt, match="stage 0"):
        F.buckle(at, stages=(("FIRE", 1e-3, 20), ("LBFGS", 1e-3, 20)), every=10)


def test_buckle_resumes_from_its_stage_checkpoints(tmp_path, monkeypatch):
    """Stopped in stage 1, a second call ends where an uninterrupted one does."""
    import sys

    stages = (("FIRE", 1e-6, 60), ("LBFGS", 1e-6, 40))

    def cyl():
        return aseleaf.cylinder(24, 4, M.Inverse(0.2), noise=1e-2, start="taper")

    whole = cyl()
    ref = F.buckle(whole, stages=stages, every=10, checkpoint_dir=tmp_path / "whole")
    R = sys.modules["aseleaf.relax"]
    real_relax = R.relax

    def dying_relax(atoms, **kw):  # stage 1 stops after 15 of its 40 steps
        if kw["meta"]["buckle_stage"] == 1:
            real_relax(atoms, **{**kw, "steps": 15})
            raise KeyboardInterrupt
        return real_relax(atoms, **kw)

    monkeypatch.setattr(R, "relax", dying_relax)
    with pytest.raises(KeyboardInterrupt):
        F.buckle(cyl(), stages=stages, every=10, checkpoint_dir=tmp_path / "cut")
    monkeypatch.setattr(R, "relax", real_relax)
    again = cyl()
    back = F.buckle(again, stages=stages, every=10, checkpoint_dir=tmp_path / "cut")
    assert back.steps == ref.steps == 100
    # the same frames, and the one written where the stop happened (step 60 + 15)
    assert [h["step"] for h in back.history] == sorted([h["step"] for h in ref.history] + [75])
    np.testing.assert_allclose(again.positions, whole.positions, atol=1e-10)
    assert back.stages[-1]["energy"] == pytest.approx(ref.stages[-1]["energy"], rel=1e-12)


@pytest.mark.parametrize("rows, a, want", [
    ([{"ripples": 0, "amplitude": 5.0}, {"ripples": 7, "amplitude": 0.2},
      {"ripples": 9, "amplitude": 0.31}, {"ripples": 4, "amplitude": 9.0}], 1.0, 2),
    ([{"ripples": 9, "amplitude": 0.31}], 2.0, None),  # 0.3 a with a = 2 is 0.6
    ([], 1.0, None)])
def test_first_onset_is_the_first_rippled_frame_above_the_amplitude(rows, a, want):
    """One onset rule for buckle() and the sweeps: ripples > 0 and amplitude ≥ 0.3 a."""
    from aseleaf.flower.buckle import first_onset

    got = first_onset(iter(rows), a)
    assert (got is None) if want is None else got is rows[want]


@pytest.mark.parametrize("name", ["buckle", "rim", "gauss_bonnet", "cylinder_grid"])
def test_the_old_module_names_still_import_with_a_deprecation_warning(name, moved_module_warns):
    """aseleaf.<name> moved to aseleaf.flower.<name>: for one release the old name gives the
    same objects and one DeprecationWarning."""
    assert moved_module_warns(f"aseleaf.{name}", f"aseleaf.flower.{name}",
                              f"aseleaf.flower.{name}") == 1
