"""README's snippets (and those of docs/results.md, where README's results went), run as
written, against the numbers the text quotes for them."""

import contextlib
import io
import math
import re
from pathlib import Path

import numpy as np
import pytest

import aseleaf

ROOT = Path(__file__).parents[1]
README = (ROOT / "README.md").read_text()
RESULTS = (ROOT / "docs" / "results.md").read_text()


def _block(first_line: str, text: str = README, name: str = "README") -> str:
    """The ```python block of ``text`` whose code contains ``first_line``."""
    for code in re.findall(r"```python\n(.*?)```", text, flags=re.S):
        if first_line in code:
            return code
    raise AssertionError(f"{name} has no python block with {first_line!r}")


@pytest.mark.slow  # relaxes the 4,800-atom strip to fmax 1e-8 (about 3 s)
def test_the_quickstart_prints_what_its_comments_say(tmp_path, monkeypatch):
    """README's quickstart, as written: a sheet built, driven by ASE's FIRE, relaxed by
    LeafNewton to the minimum (E = 1.3032479371, the main job's 10 digits), loaded back
    and exported; each print() line is the comment beside it."""
    monkeypatch.chdir(tmp_path)
    code = _block("aseleaf.mesh.export(atoms")
    assert len(code.splitlines()) <= 15
    code = code.replace("trajectory=\"leaf.traj\")", "trajectory=\"leaf.traj\", progress=False)")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README", "exec"), {})
    quoted = re.findall(r"^print\(.*#\s*(.+?)\s*$", code, flags=re.M)
    assert out.getvalue().splitlines() == quoted == ["4800 5.018", "E = 1.3032479371"]
    assert "E = 1.3032479371" in README
    assert (tmp_path / "leaf.traj").is_file() and (tmp_path / "leaf.glb").stat().st_size > 0


@pytest.mark.slow
def test_the_fire_snippet_ends_in_the_band_the_results_quote(tmp_path, monkeypatch):
    """FIRE from the analytic start (docs/results.md, Fig. strip_comparison; README's first
    snippet until the results moved there): E = 1.3054 (1.305441 and 1.305448 on two CPUs),
    2,486-2,527 steps; the page quotes both."""
    monkeypatch.chdir(tmp_path)
    code = _block("optimizer=\"FIRE\", initial=\"analytic\"", RESULTS, "docs/results.md")
    code = code.replace("trajectory=\"leaf.traj\")", "trajectory=\"leaf.traj\", progress=False)")
    scope: dict = {}
    exec(compile(code.replace("print(", "(lambda *a: None)("), "README", "exec"), scope)
    result = scope["result"]
    assert result.converged and round(result.energy, 4) == 1.3054
    assert 2_400 <= result.steps <= 2_650
    assert "E = 1.3054 (1.305441 after 2,527 steps and 1.305448 after 2,486" in " ".join(
        RESULTS.split())
    assert len(scope["atoms"]) == 4800 and scope["atoms"].calc is not None  # load() rebuilt


@pytest.mark.slow  # builds the 72,000-atom leaf of docs/results.md (3 s)
def test_the_contact_snippets_overlap_count():
    """The count docs/results.md quotes (Fig. Membrane_setup with self-contact; README's until
    the results moved there), and the per-atom mask that ``aseleaf render --color-by
    overlaps`` draws (:func:`aseleaf.contact.overlapping`) marks exactly the atoms counted."""
    from aseleaf.contact import overlapping, overlaps
    from aseleaf.mesh import atom_values

    code = _block("aseleaf.contact.overlaps(leaf)", RESULTS, "docs/results.md")
    quoted = int(re.search(r"overlaps\(leaf\)\s+# ([\d,]+)", code).group(1).replace(",", ""))
    scope = {"aseleaf": aseleaf, "math": math}
    exec(compile(code.splitlines()[0] + "\n" + code.splitlines()[1], "results", "exec"), scope)
    leaf = scope["leaf"]
    assert aseleaf.contact.overlaps(leaf) == quoted == 4554
    mask = overlapping(leaf)
    assert mask.dtype == bool and mask.sum() == overlaps(leaf) == 4554  # the quoted count
    assert np.array_equal(atom_values(leaf, "overlaps"), mask.astype(float))


@pytest.mark.slow  # builds README's 72,000-atom leaf (3 s)
def test_the_starts_snippet_lists_the_starts_it_says():
    code = _block("aseleaf.starts.applicable(")
    scope = {"aseleaf": aseleaf}
    exec(compile(code, "README", "exec"), scope)
    leaf = scope["leaf"]
    got = aseleaf.starts.applicable(leaf.calc.lattice.spec, leaf.calc.parameters["metric"])
    assert str(got) in code
    of_x = aseleaf.strip(60, 6, aseleaf.metric.parse("1 + 0.1*sin(x/5) - y/100"), period=60.0)
    got = aseleaf.starts.applicable(of_x.calc.lattice.spec, of_x.calc.parameters["metric"])
    assert got == ["flat", "waves", "refine"] and "a metric of x: flat, waves, refine" in code
