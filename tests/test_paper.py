"""Every figure of the paper has a quick version that writes non-empty pictures."""

import os

import pytest

from aseleaf import paper


def test_every_figure_is_registered_with_a_make_function():
    import importlib

    for name, (module, _) in paper.FIGURES.items():
        assert callable(importlib.import_module(f"aseleaf.figures.{module}").make), name


def test_trumpet_quick(tmp_path):
    """Fig. `trumpet` quick: (a) at the bound stays axisymmetric, (b) above it ripples."""
    s = paper.make("trumpet", tmp_path, quick=True)
    pngs = [f for f in s["files"] if str(f).endswith(".png")]
    assert len(pngs) >= 2 and all(os.path.getsize(f) > 1000 for f in pngs)
    assert s["a"]["ripples"] == 0 and s["b"]["ripples"] > 0
    assert s["a"]["bound"] == pytest.approx(1.0)


def test_example_script_runs(tmp_path, capsys):
    assert paper.script("edge", ["--out", str(tmp_path), "--quick"]) == 0
    assert '"files"' in capsys.readouterr().out
