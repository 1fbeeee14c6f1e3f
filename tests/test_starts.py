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
    assert list(starts.STARTS) == ["flat", "analytic", "taper", "waves"]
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
