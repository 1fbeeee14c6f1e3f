"""README's snippets, run as written, against the numbers README quotes for them."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

import aseleaf

README = (Path(__file__).parents[1] / "README.md").read_text()


def _block(first_line: str) -> str:
    """The ```python block of README whose code contains ``first_line``."""
    for code in re.findall(r"```python\n(.*?)```", README, flags=re.S):
        if first_line in code:
            return code
    raise AssertionError(f"README has no python block with {first_line!r}")


@pytest.mark.slow
def test_the_first_snippet_ends_in_the_band_readme_quotes(tmp_path, monkeypatch):
    """FIRE from the analytic start: E = 1.3054 (1.305441 and 1.305448 on two CPUs),
    2,486-2,527 steps; README quotes both."""
    monkeypatch.chdir(tmp_path)
    code = _block("optimizer=\"FIRE\", initial=\"analytic\"")
    code = code.replace("trajectory=\"leaf.traj\")", "trajectory=\"leaf.traj\", progress=False)")
    scope: dict = {}
    exec(compile(code.replace("print(", "(lambda *a: None)("), "README", "exec"), scope)
    result = scope["result"]
    assert result.converged and round(result.energy, 4) == 1.3054
    assert 2_400 <= result.steps <= 2_650
    assert "E = 1.3054 (1.305441 after 2,527 steps and\n1.305448 after 2,486" in README
    assert len(scope["atoms"]) == 4800 and scope["atoms"].calc is not None  # load() rebuilt


@pytest.mark.slow  # builds README's 72,000-atom leaf (3 s)
def test_the_contact_snippets_overlap_count():
    """README's count, and the per-atom mask that ``aseleaf render --color-by overlaps``
    draws (:func:`aseleaf.contact.overlapping`) marks exactly the atoms counted."""
    from aseleaf.contact import overlapping, overlaps
    from aseleaf.mesh import atom_values

    code = _block("aseleaf.contact.overlaps(leaf)")
    quoted = int(re.search(r"overlaps\(leaf\)\s+# ([\d,]+)", code).group(1).replace(",", ""))
    scope = {"aseleaf": aseleaf, "math": math}
    exec(compile(code.splitlines()[0] + "\n" + code.splitlines()[1], "README", "exec"), scope)
    leaf = scope["leaf"]
    assert aseleaf.contact.overlaps(leaf) == quoted == 4554
    mask = overlapping(leaf)
    assert mask.dtype == bool and mask.sum() == overlaps(leaf) == 4554  # README's count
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
