"""pytest-benchmark view of benchmarks/bench_kernel.py on the Fig. 1 sheet (72,000 atoms).

Run: ``python -m pytest benchmarks -q --benchmark-columns=min,median,mean`` (not part of the
test suite; nothing is asserted about time). ``python benchmarks/bench_kernel.py`` prints
the same comparisons as ratios measured in one run, and the scaling table.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_kernel import Kernels, sheet  # noqa: E402


@pytest.fixture(scope="module")
def kernels():
    k = Kernels(sheet(600, 60))
    k.check()
    return k


@pytest.mark.parametrize("name", ["kernel", "kernel2", "calculator", "plain", "numpy", "copy"])
def test_energy_forces(benchmark, kernels, name):
    benchmark(getattr(kernels, name))
