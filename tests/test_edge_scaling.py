"""examples/edge_scaling: the analysis of the edge sweeps (issue 24) on known inputs, and end
to end on a small database written by the sweep's own point runner."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scripts import load_script

ROOT = Path(__file__).parents[1] / "examples" / "edge_scaling"


def _module(name):
    return load_script(ROOT / f"{name}.py")


@pytest.fixture(scope="module")
def analyse():
    return _module("analyse")


def test_m_star_is_the_vertex_of_the_parabola_through_the_lowest_three(analyse):
    rows = [{"edge_mode": m, "energy": 2.0 * (m - 3.3) ** 2 + 40.0} for m in (2, 3, 4, 6)]
    rows.append({"edge_mode": 4, "energy": 99.0})  # a worse state with 4 waves: not E(4)
    assert analyse.m_star(rows) == pytest.approx(3.3, rel=1e-12)
    # the lowest m at the end of the scan: no parabola, m0 itself
    assert analyse.m_star([{"edge_mode": 2, "energy": 1.0}, {"edge_mode": 3, "energy": 2.0}]) == 2
    assert math.isnan(analyse.m_star([{"edge_mode": 0, "energy": 1.0}]))


def test_the_cascade_is_the_generations_while_the_wave_number_falls(analyse):
    assert analyse._cascade([8, 4, 2]) == [8, 4, 2]
    assert analyse._cascade([3, 2, 4]) == [3, 2]
    assert analyse._cascade([5, 5, 1]) == [5] and analyse._cascade([]) == []


def test_fit_recovers_known_exponents(analyse):
    table = [{"t": t, "ell": ell, "s": s, "box": 32, "box_limited": False, "lambda_star":
              3.0 * t**0.4 * ell**0.6 * s**-1.0} for t in (0.8, 1.3, 2.8) for ell in (2, 8)
             for s in (1.5, 3.0)]
    table.append({"t": 1.0, "ell": 4.0, "s": 2.0, "box": 64, "box_limited": False,
                  "lambda_star": 1e6})  # another box: not fitted
    table.append({"t": 1.0, "ell": 4.0, "s": 2.0, "box": 32, "box_limited": True,
                  "lambda_star": 1e6})  # one wave a period: the box's λ, not fitted
    f = analyse.fit(table)
    assert (f["alpha"], f["beta"], f["gamma"]) == pytest.approx((0.4, 0.6, -1.0), abs=1e-10)
    assert f["points"] == 12 and math.exp(f["c"]) == pytest.approx(3.0)


@pytest.mark.slow
def test_analysis_end_to_end_on_a_small_sweep(tmp_path, analyse, capsys, is_picture):
    """Three starts of the ℓ = 2 sheet of edge_ell (64 × 13 × 2) and one of three layers,
    relaxed by the sweep's point runner into a database; the analysis reads them back."""
    from aseleaf.sweep import db as sweep_db
    from aseleaf.sweep import load_sweep
    from aseleaf.sweep.point import run_point

    make = _module("make_sweeps")
    text = (ROOT / "edge_ell.toml").read_text().replace("steps = 200000", "steps = 1500")
    text = text.replace("escape = true", "escape = false")  # the escapes cost a minute here
    lines = [ln for ln in text.splitlines() if not ln.startswith('"')]
    spec = {"layers": (2,), "ell": (2.0,), "s": (2.0,)}
    cols = make.points(spec)
    cols3 = make.points({**spec, "layers": (3,)})
    keep = [0, 2, 4]
    zipped = {k: [v[i] for i in keep] + [cols3[k][2]] for k, v in cols.items()}
    lines += [f'"{k}" = {json.dumps(v)}' for k, v in zipped.items()]
    (tmp_path / "edge_ell.toml").write_text("\n".join(lines) + "\n")
    sweep = load_sweep(tmp_path / "edge_ell.toml")
    db = sweep_db.connect(str(tmp_path / "edge.db"))
    for p in sweep.points:
        r = run_point(p.config, stability=True)
        assert r["status"] == "done", r.get("error")
        sweep_db.write_result(db, sweep, p, r)
    assert analyse.main([str(tmp_path / "edge.db"), "--out", str(tmp_path / "out"),
                         "--bootstraps", "20"]) == 0
    out = capsys.readouterr().out
    assert "2 points, 4 rows" in out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["points"] == 2 and summary["largest_sheet_atoms"] == 64 * 13 * 3
    table = (tmp_path / "out" / "points.csv").read_text().splitlines()
    assert len(table) == 3 and table[0].startswith("layers,t,ell,s,box,starts")
    for name in ("lambda_vs_t", "lambda_vs_ell", "lambda_vs_s", "energy_vs_m", "waves_vs_y"):
        assert is_picture(tmp_path / "out" / f"{name}.png")
    assert summary["fit_lambda_star"]["points"] == 2
    assert all(np.isfinite(summary["bootstrap"][k]["std"]) for k in ("alpha", "beta", "gamma"))
