"""The registry of starting shapes (aseleaf.starts), read by the builders, relax() and configs."""

import math

import numpy as np
import pytest

import aseleaf
from aseleaf import metric as M
from aseleaf import starts
from aseleaf.config import parse_config
from aseleaf.errors import InputError

PAPER_R = 200 / math.pi


def test_every_start_is_documented_and_lists_its_options():
    assert list(starts.STARTS) == ["flat", "analytic", "taper", "waves", "elastica", "refine"]
    for s in starts.STARTS.values():
        assert s.function.__doc__ and s.summary
        assert all(k.isidentifier() for k in s.options)
    assert starts.STARTS["waves"].options["noise"] == 0.0
    assert set(starts.STARTS["flat"].options) == {"noise", "seed"}


def test_builders_return_the_ideal_sheet():
    """Like ase.build: no noise unless asked, so a sheet at its rest metric has E = 0."""
    at = aseleaf.strip(20, 6, "1", period=20.0)
    assert at.get_potential_energy() == pytest.approx(0.0, abs=1e-24)
    np.testing.assert_array_equal(at.positions, at.arrays["material"])
    cyl = aseleaf.cylinder(24, 4, "1")
    r_i = np.hypot(cyl.positions[:, 0], cyl.positions[:, 1])
    np.testing.assert_allclose(r_i, 24 / (2 * math.pi) + cyl.arrays["material"][:, 2],
                               rtol=1e-13)
    noisy = aseleaf.strip(20, 6, "1", period=20.0, noise=1e-2, seed=3)
    dz_i = noisy.positions[:, 2] - noisy.arrays["material"][:, 2]
    assert 0.7e-2 < dz_i.std() < 1.3e-2


def test_relax_flat_start_adds_seeded_noise():
    at = aseleaf.strip(20, 6, "1", period=20.0)
    r = aseleaf.relax(at, steps=0, initial="flat", seed=1)
    dz_i = at.positions[:, 2] - at.arrays["material"][:, 2]
    assert r.initial == "flat" and 0.7e-3 < dz_i.std() < 1.3e-3
    again = aseleaf.strip(20, 6, "1", period=20.0)
    aseleaf.relax(again, steps=0, initial="flat", seed=1)
    np.testing.assert_array_equal(again.positions, at.positions)


def test_analytic_start_takes_an_expression_whose_sqrt_gxx_is_linear_in_y():
    """The issue's example: "1 - y/63.66" is the paper's linear metric written as text."""
    text = aseleaf.strip(200, 12, "1 - y/63.66", period=150)
    exact = aseleaf.strip(200, 12, M.Linear(1.0, 63.66), period=150)
    np.testing.assert_allclose(starts.analytic(text), starts.analytic(exact), atol=1e-6)
    r = aseleaf.relax(text, steps=0, initial="analytic")
    assert r.initial == "analytic" and r.energy < 10


@pytest.mark.parametrize("metric", [M.Exponentials([(1.0, 80.0)]), M.Inverse(0.01),
                                    M.Tensor(gxx="(1 - y/70)**2")])
def test_analytic_start_linearises_a_curved_metric_on_the_centre_line(metric):
    """√g_xx(y) ≈ s0 + s0'·y: the start equals that of the linear metric with R = −s0/s0'."""
    prof = M.y_profile(metric)
    s0, ds0 = float(prof.sqrt_gxx(0.0)), float(prof.dsqrt_gxx(0.0))
    at = aseleaf.strip(200, 12, metric, period=150.0 * s0)
    linear = aseleaf.strip(200, 12, M.Linear(s0, -s0 / ds0), period=150.0 * s0)
    np.testing.assert_allclose(starts.analytic(at), starts.analytic(linear), atol=1e-5)


def test_a_metric_of_x_has_only_the_flat_and_wave_starts():
    at = aseleaf.strip(60, 6, "1 - y/60 + 0.01*sin(x)", period=50.0)
    with pytest.raises(InputError, match="needs √g_xx of y alone.*starts for this metric: "
                       "flat, waves"):
        aseleaf.relax(at, steps=0, initial="analytic")
    cyl = aseleaf.cylinder(24, 4, M.Tensor(gxx="1", gxy="0.1*cos(x)"))
    with pytest.raises(InputError, match="starts for this metric: flat"):
        starts.positions(cyl, "taper")
    assert starts.applicable(cyl.calc.lattice.spec, cyl.calc.parameters["metric"]) == ["flat"]


def test_start_options_are_checked():
    at = aseleaf.strip(20, 6, "1 - y/30", period=18.0)
    with pytest.raises(InputError, match="has no option 'modez'; its options are modes, seed"):
        starts.positions(at, "waves", modez=[(2, 1.0, 10.0)])
    with pytest.raises(InputError, match="initial must be one of current, flat, analytic"):
        aseleaf.relax(at, initial="wavy")
    with pytest.raises(InputError, match="n_periods must be a positive integer"):
        starts.positions(at, "analytic", n_periods=0)


def _long_strip_start(n: int) -> np.ndarray:
    """What examples/long_strips.py relaxed for n periods: one Euler-Lagrange wave, θf = nπ."""
    from aseleaf import strips

    s = strips.PaperStrip(periods=n)
    at = strips.sheet(s)
    return strips.el_positions(at, strips.euler_lagrange(s, waves=1), s)


def _paper_config(n: int, **start) -> dict:
    """examples/long_strips.toml's point n: L = 200n, λ = 150n, √g_xx = 1 − πy/200."""
    return {"sheet": {"nx": 200 * n, "ny": 12, "period": 150.0 * n},
            "metric": {"kind": "linear", "sqrt_g0": 1.0, "R": PAPER_R},
            "relax": {"initial": "elastica", "steps": 0}, "start": start}


def test_elastica_start_is_the_long_strips_shape():
    """n = 1: the Euler-Lagrange solution of θf = π, as long_strips.py mapped it, to 1e-12 a;
    the config's start (relax.initial = "elastica") and its lattice energy (README: 4.98)."""
    cfg = parse_config(_paper_config(1, waves=1))
    at = cfg.build()
    r = aseleaf.relax(at, steps=0, initial="elastica", start_options=cfg.start)
    np.testing.assert_allclose(at.positions, _long_strip_start(1), rtol=0, atol=1e-12)
    assert r.initial == "elastica" and r.energy == pytest.approx(4.98, abs=0.01)
    # the default: one wave per analytic period, here one
    np.testing.assert_array_equal(starts.positions(cfg.build(), "elastica"), at.positions)


@pytest.mark.slow
def test_elastica_start_of_one_long_wave_over_two_periods(monkeypatch):
    """n = 2, waves = 1: long_strips.py's shape (continuation to θf = 2π, ~20 s). The start
    asks for that solution (√g0 = 4/3, θf = 2π) and lays it on the lattice the same way."""
    from aseleaf import elastica, strips

    s = strips.PaperStrip(periods=2)
    sol = strips.euler_lagrange(s, waves=1)
    asked = []
    monkeypatch.setattr(elastica, "solve_period", lambda *a: asked.append(a) or sol)
    at = parse_config(_paper_config(2, waves=1)).build()
    pos = starts.positions(at, "elastica", waves=1)
    assert len(asked) == 1 and asked[0] == pytest.approx((4 / 3, 2 * math.pi), rel=1e-14)
    np.testing.assert_allclose(pos, strips.el_positions(strips.sheet(s), sol, s), rtol=0,
                               atol=1e-10)


def test_elastica_start_scales_the_centre_line_by_sqrt_gxx_0():
    """√g_xx = 1.2(1 − y/R) at λ = 180: rows start near their rest length 1.2·L as for
    s0 = 1, not crushed to L."""
    at = aseleaf.strip(200, 12, M.Linear(1.2, 1.2 * PAPER_R), period=180.0)
    at.positions = starts.positions(at, "elastica")
    assert at.get_potential_energy() < 10


@pytest.mark.parametrize("metric, period, match", [
    (M.Inverse(0.01), 150.0, "linear in y.*departs from its tangent at y = 0 by 0.00"),
    ("1 - y/63.66 + 0.001*y**2", 150.0, "linear in y"),
    ("1 - y/63.66 + 0.01*sin(x)", 150.0, "needs √g_xx of y alone"),
    (M.Linear(1.0, PAPER_R), 250.0, "compressed into its period.*0.8 must exceed 1"),
    (M.Linear(1.0, PAPER_R), None, "for x-periodic strips"),
])
def test_elastica_start_refuses_what_eq_var4_does_not_describe(metric, period, match):
    at = aseleaf.strip(200, 12, metric, period=period)
    spec, g = at.calc.lattice.spec, at.calc.parameters["metric"]
    with pytest.raises(InputError, match=match):
        starts.positions(at, "elastica")
    assert "elastica" not in starts.applicable(spec, g)
    assert "elastica" in starts.applicable(spec, {"kind": "linear", "sqrt_g0": 1.0,
                                                  "R": PAPER_R}) or period != 150.0


def test_elastica_start_options_are_checked():
    at = aseleaf.strip(200, 12, M.Linear(1.0, PAPER_R), period=150.0)
    with pytest.raises(InputError, match="waves must be a positive integer"):
        starts.positions(at, "elastica", waves=0)
    with pytest.raises(InputError, match="relax.initial = 'elastica'.*no option 'wave'"):
        parse_config(_paper_config(1, wave=1))


def _config(**start):
    data = {"sheet": {"nx": 40, "ny": 6, "period": 30.0, "origin": "edge"},
            "metric": {"sqrt_gxx": "0.7*exp(-y/4) + 0.3*exp(-y/12)"},
            "relax": {"initial": "waves", "steps": 0, "seed": 2}}
    if start:
        data["start"] = start
    return data


def test_config_chooses_the_wave_start_with_its_options():
    cfg = parse_config(_config(modes=[[3, 0.7, 4.0], [1, 0.3, 12.0]]))
    assert cfg.start == {"modes": [[3, 0.7, 4.0], [1, 0.3, 12.0]]}
    at = cfg.build()
    r = aseleaf.relax(at, steps=0, initial="waves", seed=2, noise=0.0,
                      start_options=cfg.start)
    expected = starts.waves(cfg.build(), modes=[(3, 0.7, 4.0), (1, 0.3, 12.0)], seed=2)
    np.testing.assert_array_equal(at.positions, expected)
    assert r.initial == "waves"


@pytest.mark.parametrize("start, match", [
    ({"modez": [[2, 1.0, 3.0]]}, "start has no option 'modez'"),
    ({"seed": 3}, "start.seed: the start's seed is relax.seed"),
])
def test_config_refuses_bad_start_options(start, match):
    with pytest.raises(InputError, match=match):
        parse_config(_config(**start))


def test_config_refuses_start_options_without_a_named_start():
    data = _config(modes=[[2, 1.0, 3.0]])
    data["relax"]["initial"] = "old.traj"
    with pytest.raises(InputError, match="takes none"):
        parse_config(data)


def _edge_strip(nx, ny, ell, period, layers=2):
    return aseleaf.strip(nx, ny, f"0.7*exp(-y/{ell}) + 0.3*exp(-y/{3 * ell})", period=period,
                         origin="edge", layers=layers)


def _smooth(X_i3, lam, L, ell=5.0):
    """A smooth bent shape of material points: waves decaying in y, the layers along z."""
    q = 2 * np.pi * X_i3[:, 0] / L
    return np.column_stack([X_i3[:, 0] * lam / L + 0.3 * np.sin(q),
                            X_i3[:, 1] + 0.2 * np.cos(q),
                            1.5 * np.sin(q) * np.exp(-X_i3[:, 1] / ell) + X_i3[:, 2]])


@pytest.mark.parametrize("layers", [2, 3])
def test_refine_of_the_flat_coarse_strip_is_the_flat_strip(layers):
    coarse = _edge_strip(40, 8, 3.0, 20.0, layers)
    fine = _edge_strip(80, 16, 6.0, 41.0, layers)
    np.testing.assert_allclose(starts.positions(fine, "refine", coarse=coarse),
                               starts.positions(fine, "flat", noise=0), rtol=0, atol=1e-12)


def test_refine_by_one_gives_the_coarse_sheet_back():
    sheet = _edge_strip(30, 6, 3.0, 20.0)
    sheet.positions = _smooth(sheet.calc.lattice.material_i3, 20.0, 30)
    np.testing.assert_allclose(starts.refine(sheet, coarse=sheet), sheet.positions, atol=1e-12)


@pytest.mark.parametrize("nx, ny", [(40, 8), (80, 16)])
def test_refine_scales_a_smooth_shape_up_to_second_order_interpolation(nx, ny):
    coarse = _edge_strip(nx, ny, 3.0, 20.0)
    ell = 5.0 * nx / 40                        # the shape's scales grow with the sheet
    coarse.positions = _smooth(coarse.calc.lattice.material_i3, 20.0, nx, ell)
    f, lam = 2, 41.0
    fine = _edge_strip(f * nx, f * ny, 6.0, lam)
    mid = starts.refine(fine, coarse=coarse).reshape(2, f * ny, f * nx, 3).mean(axis=0)
    X = fine.calc.lattice.material_i3.reshape(2, f * ny, f * nx, 3).mean(axis=0).reshape(-1, 3)
    want = f * _smooth(X / f, 20.0, nx, ell)
    want[:, 0] *= lam / (f * 20.0)
    err = np.abs(mid.reshape(-1, 3) - want).max()
    # linear interpolation: error ∝ (a/wavelength)², about 0.013 at nx = 40, 4× less at 80
    assert err < 0.02 * (40 / nx) ** 2


def test_refine_does_not_care_which_periodic_image_an_atom_is_in(tmp_path):
    coarse = _edge_strip(40, 8, 3.0, 20.0)
    coarse.positions = _smooth(coarse.calc.lattice.material_i3, 20.0, 40)
    fine = _edge_strip(80, 16, 6.0, 41.0)
    ref = starts.refine(fine, coarse=coarse)
    coarse.positions[::3, 0] += 20.0          # every third atom one period on
    dx = starts.refine(fine, coarse=coarse) - ref
    np.testing.assert_allclose(dx[:, 1:], 0, atol=1e-12)
    np.testing.assert_allclose(dx[:, 0] - 41.0 * np.round(dx[:, 0] / 41.0), 0, atol=1e-11)
    path = tmp_path / "coarse.traj"
    aseleaf.relax(coarse, steps=1, trajectory=path, progress=False, handle_signals=False)
    assert starts.refine(fine, coarse=str(path)).shape == ref.shape


@pytest.mark.parametrize("fine, match", [
    (lambda: _edge_strip(80, 12, 6.0, 41.0), r"must be f ≥ 1 times the coarse one \(40 × 8\)"),
    (lambda: _edge_strip(80, 16, 6.0, 41.0, layers=3), r"layers differ \(2 coarse, 3 here\)"),
    (lambda: aseleaf.strip(80, 16, "1", origin="edge"), "x-periodic strips"),
])
def test_refine_refuses_sheets_it_cannot_map(fine, match):
    with pytest.raises(InputError, match=match):
        starts.refine(fine(), coarse=_edge_strip(40, 8, 3.0, 20.0))


def test_refine_needs_a_coarse_sheet():
    with pytest.raises(InputError, match="needs coarse="):
        starts.positions(_edge_strip(80, 16, 6.0, 41.0), "refine")
