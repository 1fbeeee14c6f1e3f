"""pytest-benchmark view of benchmarks/bench_contact.py: energy + forces on the Fig. 1 sheet
(72,000 atoms) with the self-contact term off and on, one search of its Verlet list and one
refilter of the working list.

Run: ``python -m pytest benchmarks/test_bench_contact.py -q --benchmark-columns=min,median``
(not part of the test suite; nothing is asserted about time). ``python
benchmarks/bench_contact.py`` prints the same comparisons as ratios measured in one run.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_contact import waves_start  # noqa: E402
from bench_kernel import sheet  # noqa: E402


@pytest.fixture(scope="module", params=["flat", "waves"])
def start(request):
    return sheet(600, 60) if request.param == "flat" else waves_start()


@pytest.mark.parametrize("contact", [None, True], ids=["off", "on"])
def test_energy_forces(benchmark, start, contact):
    from aseleaf.calculator import LeafCalculator

    at = start.copy()
    at.calc = LeafCalculator(**{**start.calc.todict(), "contact": contact})

    def call():
        at.positions[0, 2] += 1e-12
        at.get_forces()

    benchmark(call)


def test_rebuild(benchmark, start):
    from aseleaf import contact
    from aseleaf.calculator import LeafCalculator

    calc = LeafCalculator(**{**start.calc.todict(), "contact": True})
    term, p = calc.contact_term, calc.contact_term.params
    pos, cellx = np.ascontiguousarray(start.positions), np.array(start.cell[0])
    benchmark(contact.far_pairs, term, pos, cellx, p.radius + p.skin, p.exclusion)


def test_refilter(benchmark, start):
    from aseleaf.calculator import LeafCalculator

    at = start.copy()
    at.calc = LeafCalculator(**{**start.calc.todict(), "contact": True})
    at.get_forces()
    term = at.calc.contact_term
    pos, cellx = np.ascontiguousarray(at.positions), np.array(at.cell[0])
    benchmark(term._refilter, pos, cellx)
