"""``aseleaf shoot``: the Euler–Lagrange solution of Eq. `VAR4` by shooting"""

from __future__ import annotations

import json
import sys

from ..errors import InputError
from .exits import EXIT_DIVERGED

NAME = "shoot"
HELP = "Euler–Lagrange solution of Eq. VAR4 by shooting"


def add_arguments(parser) -> None:
    """Declare ``aseleaf shoot``'s arguments: ``--sqrt-g0``, ``--theta-f``, ``--C1``,
    ``--C2``, ``--guess``, ``--segments``, ``--json``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, one of the subparsers of :func:`aseleaf.cli.main`.
    """
    parser.add_argument("--sqrt-g0", required=True, help="L/λ, e.g. 4/3")
    parser.add_argument("--theta-f", required=True, help="period in θ, e.g. pi")
    parser.add_argument("--C1", default="2", help="bending modulus of Eq. MIN1 (default 2)")
    parser.add_argument("--C2", default="3", help="torsion modulus of Eq. MIN1 (default 3)")
    parser.add_argument("--guess",
                        help="u4,phidot0,px to start from (default: the analytic solution)")
    parser.add_argument("--segments", type=float, default=None,
                        help="multiple-shooting segment length in θ (default: single shooting)")
    parser.add_argument("--json", action="store_true", help="print JSON")


def run(args) -> int:
    """Solve the Euler–Lagrange equations of Eq. `VAR4` by shooting
    (:func:`aseleaf.elastica.shoot`) and print the solution (u4, phidot0, px, θ_f,
    √g0, E in 𝒦a³), as a line or JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The arguments :func:`add_arguments` declares, parsed.

    Returns
    -------
    int
        0, or :data:`~aseleaf.cli.EXIT_DIVERGED` (3) when shooting fails.

    Raises
    ------
    aseleaf.errors.InputError
        If a number does not parse or is not finite, ``--guess`` is not three
        numbers, or the solver refuses its arguments.
    """
    from .. import elastica

    sqrt_g0 = _number(args.sqrt_g0, "--sqrt-g0")
    theta_f = _number(args.theta_f, "--theta-f")
    C1, C2 = _number(args.C1, "--C1"), _number(args.C2, "--C2")
    guess = None
    if args.guess:
        parts = args.guess.split(",")
        if len(parts) != 3:
            raise InputError(f"--guess takes u4,phidot0,px (three numbers), got {args.guess!r}")
        guess = tuple(_number(t, "--guess") for t in parts)
    try:
        sol = elastica.shoot(sqrt_g0=sqrt_g0, theta_f=theta_f, C1=C1, C2=C2, guess=guess,
                             **({} if args.segments is None else
                                {"segment_length": args.segments}))
    except elastica.ShootingError as exc:
        print(f"aseleaf: shooting failed: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except ValueError as exc:
        raise InputError(str(exc)) from None
    d = sol.todict()
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        print(f"u4(0) = {d['u4']:.6f}  phidot(0) = {d['phidot0']:.6f}  px = {d['px']:.6f}  "
              f"theta_f = {d['theta_f']:.6f}  sqrt_g0 = {d['sqrt_g0']:.6f}  "
              f"E = {d['energy']:.6f} K a^3 (L = 200, R = 200/pi)")
    return 0


def _number(text: str, name: str) -> float:
    """A number from text like ``4/3`` or ``pi``, through the safe expression parser."""
    import math

    import numpy as np

    from ..metric import MetricError, compile_expression

    try:
        value = float(compile_expression(text)(np.array(0.0), np.array(0.0)))
    except MetricError as exc:
        raise InputError(f"{name} = {text!r} is not a number: {exc}") from None
    if not math.isfinite(value):
        raise InputError(f"{name} = {text!r} is not a finite number")
    return value
