"""Numba's kernels compiled before a run is timed.

The first run on a CPU compiles aseleaf's kernels (measured: 41 s for README's
main job with an empty cache, of which 23 s fell inside the relaxation's wall
time, against 2.8 s and 0.6 s once cached); Numba keeps them in ``__pycache__``
(``cache=True``) and later runs load them. :func:`compile_kernels` makes that
happen up front: :func:`aseleaf.relax` on a 12 × 4 sheet of the same kind
(geometry, layers, contact options, optimizer), then the overlap count of the
CLI's summary, so that ``RelaxResult.wall_s`` counts relaxation only. Past
:data:`ANNOUNCE_AFTER` seconds it says on stderr what it is doing.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = ["compile_kernels", "ANNOUNCE_AFTER"]

#: seconds of warm-up after which the wait is explained on stderr (loading cached kernels
#: takes a fraction of a second; compiling them, tens of seconds)
ANNOUNCE_AFTER = 1.5

_done: set[tuple] = set()  # what this process has warmed up already


def compile_kernels(atoms, optimizer: str, free_period: bool, relax: Callable[..., Any],
                    announce: bool = True) -> float:
    """Compile (or load from Numba's cache) every kernel a relaxation of ``atoms`` by
    ``optimizer`` calls, on a 12 × 4 sheet of the same geometry, layers and contact
    options; once per process for each such kind of run.

    Parameters
    ----------
    atoms : ase.Atoms
        A sheet with its :class:`~aseleaf.calculator.LeafCalculator`.
    optimizer : str
        A name of :data:`aseleaf.optimize.registry.OPTIMIZERS`.
    free_period : bool
        Whether the run relaxes λ too (the stress kernels).
    relax : callable
        :func:`aseleaf.relax` (passed in: that module calls this one).
    announce : bool
        Say on stderr, after :data:`ANNOUNCE_AFTER` s, that kernels are being compiled,
        and when they are done.

    Returns
    -------
    float
        The seconds spent (0 when this kind of run was warmed up before).
    """
    params = atoms.calc.parameters
    sheet, contact = params["sheet"], params.get("contact")
    key = (sheet.get("geometry", "strip"), sheet.get("period") is not None,
           int(sheet.get("layers", 2)), repr(contact), optimizer, bool(free_period))
    if key in _done:
        return 0.0
    t0 = time.perf_counter()
    timer = None
    if announce:
        timer = threading.Timer(ANNOUNCE_AFTER, lambda: print(
            "aseleaf: compiling the kernels for this CPU (the first run only; Numba caches "
            "them; not counted in the run's wall time) ...", file=sys.stderr, flush=True))
        timer.daemon = True
        timer.start()
    _done.add(key)  # first: the tiny run goes through relax(), which calls this
    try:
        _tiny_run(key, contact, optimizer, free_period, relax)
    except Exception:  # a warm-up that fails costs nothing: the run compiles what it needs
        pass
    except BaseException:  # Ctrl-C: the next run warms up again
        _done.discard(key)
        raise
    finally:
        if timer is not None:
            timer.cancel()
    took = time.perf_counter() - t0
    if announce and took > ANNOUNCE_AFTER:
        print(f"aseleaf: kernels ready in {took:.1f} s", file=sys.stderr, flush=True)
    return took


def _tiny_run(key: tuple, contact: dict[str, Any] | None, optimizer: str,
              free_period: bool, relax: Callable[..., Any]) -> None:
    """relax() on a 12 × 4 sheet of the same kind: the same loop, checks and optimizer."""
    from .contact import overlaps
    from .sheet import cylinder, strip

    geometry, periodic, layers = key[:3]
    make = cylinder if geometry == "cylinder" else strip
    extra = {"period": 12.0} if geometry == "strip" and periodic else {}
    tiny = make(12, 4, {"kind": "linear", "sqrt_g0": 1.0, "R": 1e6}, layers=layers,
                contact=contact, noise=0.05, seed=0, **extra)
    free = free_period and geometry == "strip" and periodic
    relax(tiny, fmax=1e-8, steps=40, optimizer=optimizer, free_period=free, progress=False,
          handle_signals=False)  # LeafNewton tries its Newton phase below fmax 1e-2
    overlaps(tiny)  # the CLI's summary counts them (the contact search's kernels)
