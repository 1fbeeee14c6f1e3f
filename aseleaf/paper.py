"""The paper's figures, by their LaTeX labels: ``aseleaf paper NAME --out DIR [--quick]``.

Each figure lives in its own module under :mod:`aseleaf.figures` as
``make(out: Path, quick: bool = False) -> dict``: it writes its files (PNG and
PDF pictures, trajectories, meshes, tables) into ``out`` and returns a summary
of what it measured, with ``"files"`` listing what it wrote. ``quick`` sizes
run in under a minute.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from .errors import InputError

#: label -> (module under aseleaf.figures, one-line description)
FIGURES: dict[str, tuple[str, str]] = {
    "Membrane_setup": ("membrane_setup", "600×60×2 sheet, √g_xx = 0.7e^(−y/12) + 0.3e^(−y/36): "
                       "two generations of waves"),
    "trumpet": ("trumpet", "cylinders below (a) and above (b) the Gauss–Bonnet bound Eq. G-B6"),
    "edge": ("edge", "l^y against l^x of Eq. r for several √g0 at fixed λ"),
    "strip_comparison": ("strip_comparison", "analytic, Euler–Lagrange and direct minimisation "
                         "of the L/λ = 4/3 strip"),
    "strip_comparison2": ("strip_comparison2", "lowest-energy Euler–Lagrange solution at "
                          "√g0 = 4/3 against the analytic one"),
    "composite_strip": ("composite_strip", "the same strip three times as long (3λ, 3L)"),
}


def names() -> list[str]:
    """The labels of the paper's figures, in :data:`FIGURES`' order.

    Returns
    -------
    list of str
        The LaTeX labels :func:`make` takes.

    Examples
    --------
    >>> names()[:2]
    ['Membrane_setup', 'trumpet']
    """
    return list(FIGURES)


def make(name: str, out: str | Path, quick: bool = False, contact: bool | dict | None = None,
         start: str | None = None) -> dict[str, Any]:
    """Make figure ``name`` into folder ``out``; returns its summary.

    ``contact`` (the self-contact option of :mod:`aseleaf.contact`) and
    ``start`` go to figures whose ``make`` takes them (contact: Fig.
    `Membrane_setup` and Fig. `trumpet`; start: Fig. `Membrane_setup`, "waves" or "ramp").

    Parameters
    ----------
    name : str
        A figure label, a key of :data:`FIGURES`.
    out : str or pathlib.Path
        The folder to write into (created if missing).
    quick : bool, default False
        Small sizes that run in under a minute.
    contact : bool, dict or None, optional
        The self-contact option, for figures that take it (None or False: not
        passed).
    start : str, optional
        The start shape, for figures that take it.

    Returns
    -------
    dict
        The figure's summary of what it measured; ``"files"`` lists the files
        written.

    Raises
    ------
    aseleaf.errors.InputError
        If ``name`` is not a figure, or ``contact`` or ``start`` is given to a
        figure that takes none.

    Examples
    --------
    >>> make("trumpet", "figures", start="waves")
    Traceback (most recent call last):
    ...
    aseleaf.errors.InputError: figure 'trumpet' takes no start option; figures with one: ...
    """
    if name not in FIGURES:
        raise InputError(f"unknown figure {name!r}; the paper's figures are {', '.join(FIGURES)}")
    module = importlib.import_module(f"aseleaf.figures.{FIGURES[name][0]}")
    options = {k: v for k, v in (("contact", contact), ("start", start)) if v not in (None, False)}
    for key in options:
        if key not in _takes(FIGURES[name][0]):
            with_it = [n for n, (m, _) in FIGURES.items() if key in _takes(m)]
            raise InputError(f"figure {name!r} takes no {key} option; figures with one: "
                             f"{', '.join(with_it)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return module.make(out, quick=quick, **options)


def _takes(module_name: str) -> set[str]:
    """The keyword arguments of a figure module's ``make``."""
    import inspect

    module = importlib.import_module(f"aseleaf.figures.{module_name}")
    return set(inspect.signature(module.make).parameters)


def script(name: str, argv: list[str] | None = None) -> int:
    """``python examples/NAME.py --out DIR [--quick]``: make one figure, print its summary.

    Parameters
    ----------
    name : str
        The figure label (a key of :data:`FIGURES`).
    argv : list of str, optional
        The script's arguments (default: ``sys.argv[1:]``): ``--out DIR``
        (default ``figures``) and ``--quick``.

    Returns
    -------
    int
        0; the summary of :func:`make` is printed as JSON.
    """
    import argparse
    import json

    parser = argparse.ArgumentParser(description=f"Fig. {name}: {FIGURES[name][1]}")
    parser.add_argument("--out", default="figures", help="output folder (default: figures)")
    parser.add_argument("--quick", action="store_true", help="small sizes, under a minute")
    args = parser.parse_args(argv)
    summary = make(name, args.out, quick=args.quick)
    print(json.dumps(summary, indent=2, default=str))
    return 0
