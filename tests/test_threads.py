"""aseleaf.threads: the first sheet of a process holds BLAS to ASELEAF_BLAS_THREADS threads."""

import json
import subprocess
import sys

import pytest

from aseleaf.errors import InputError
from aseleaf.threads import ENV, blas_threads

PROBE = """
import json
import numpy, scipy.linalg  # their BLAS loaded, as ASE loads them
from threadpoolctl import threadpool_info, threadpool_limits
threadpool_limits(limits=2, user_api="blas")  # as OpenBLAS starts on a 2-core machine
import aseleaf
before = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
aseleaf.strip(8, 4, "1", period=8.0)
after = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
print(json.dumps([before, after]))
"""


@pytest.mark.parametrize("value, expected", [(None, 1),
                                             pytest.param("3", 3, marks=pytest.mark.slow),
                                             pytest.param("0", 2, marks=pytest.mark.slow)])
def test_a_sheet_holds_blas_to_its_threads(value, expected):
    env = {k: v for k, v in __import__("os").environ.items() if k != ENV}
    if value is not None:
        env[ENV] = value
    p = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env,
                       timeout=120, check=True)
    before, after = json.loads(p.stdout)
    assert before and set(before) == {2}
    assert set(after) == {expected}


@pytest.mark.parametrize("value", ["one", "-1", "1.5"])
def test_a_bad_thread_count_names_the_value(monkeypatch, value):
    monkeypatch.setenv(ENV, value)
    with pytest.raises(InputError, match=f"{ENV}='{value}': give a number of threads ≥ 1, or 0"):
        blas_threads()
