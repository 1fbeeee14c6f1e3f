"""aseleaf.warmup: every kernel a relaxation calls is ready before its wall time starts."""

import json
import subprocess
import sys
import textwrap

import pytest

import aseleaf
from aseleaf import warmup

# In a fresh process (this one has loaded kernels already): warm up, count the compiled (or
# cache-loaded) signatures of every aseleaf kernel, relax, count again.
SCRIPT = textwrap.dedent("""
    import json, sys
    import numba
    import aseleaf
    from aseleaf.contact import overlaps
    from aseleaf.warmup import compile_kernels

    def signatures():
        out = {}
        for name, mod in list(sys.modules.items()):
            if name.startswith("aseleaf"):
                for key, f in vars(mod).items():
                    if isinstance(f, numba.core.dispatcher.Dispatcher):
                        out[f"{name}.{key}"] = len(f.signatures)
        return out

    geometry, optimizer, free, contact = json.loads(sys.argv[1])
    make = aseleaf.cylinder if geometry == "cylinder" else aseleaf.strip
    extra = {"period": 30.0} if geometry == "strip" else {}
    at = make(30, 6, {"kind": "linear", "sqrt_g0": 1.0, "R": 40.0}, contact=contact,
              noise=0.02, seed=1, **extra)
    compile_kernels(at, optimizer, free, aseleaf.relax, announce=False)
    before = signatures()
    aseleaf.relax(at, fmax=1e-5, steps=300, optimizer=optimizer, free_period=free,
                  progress=False)
    overlaps(at)
    after = signatures()
    print(json.dumps({k: (before.get(k, 0), n) for k, n in after.items()
                      if n != before.get(k, 0)}))
""")


@pytest.mark.slow
@pytest.mark.parametrize("kind", [("strip", "LeafNewton", False, None),
                                  ("strip", "LeafLBFGS", True, None),
                                  ("cylinder", "FIRE", False, True)])
def test_a_run_compiles_nothing_after_the_warm_up(kind):
    out = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(kind)], check=True,
                         capture_output=True, text=True).stdout
    assert json.loads(out) == {}  # no kernel gained a signature inside the run


def test_the_warm_up_is_once_per_kind_of_run_and_announced(monkeypatch, capsys):
    at = aseleaf.strip(20, 4, {"kind": "linear", "sqrt_g0": 1.0, "R": 40.0}, period=20.0)
    monkeypatch.setattr(warmup, "_done", set())
    monkeypatch.setattr(warmup, "ANNOUNCE_AFTER", 0.0)
    assert warmup.compile_kernels(at, "FIRE", False, aseleaf.relax) > 0
    err = capsys.readouterr().err
    assert "compiling the kernels" in err and "kernels ready in" in err
    assert warmup.compile_kernels(at, "FIRE", False, aseleaf.relax) == 0.0  # done already
    assert warmup.compile_kernels(at, "LeafLBFGS", False, aseleaf.relax, announce=False) > 0
    assert capsys.readouterr().err == ""
