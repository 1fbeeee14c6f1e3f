"""``aseleaf info``: what an aseleaf trajectory holds"""

from __future__ import annotations

import argparse
import json

NAME = "info"
HELP = "describe an aseleaf trajectory"
INFO_STABILITY_ATOMS = 20_000


def add_arguments(parser) -> None:
    """Declare ``aseleaf info``'s arguments: the trajectory, ``--json``, ``--stability``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, one of the subparsers of :func:`aseleaf.cli.main`.
    """
    parser.add_argument("traj")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--stability", action=argparse.BooleanOptionalAction, default=None,
                        help="minimum or saddle: the lowest eigenvalues of the Hessian "
                             f"(default: on for sheets up to {INFO_STABILITY_ATOMS} atoms)")


def run(args) -> int:
    """Print what a trajectory holds: frames, atoms, bonds, sheet, metric, energy (𝒦a³),
    fmax, the contact report (:func:`aseleaf.mesh.contact_report`) and, for sheets up to
    :data:`INFO_STABILITY_ATOMS` atoms or with ``--stability``, the lowest Hessian
    eigenvalues; as aligned lines or JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The arguments :func:`add_arguments` declares, parsed.

    Returns
    -------
    int
        0.

    Raises
    ------
    aseleaf.errors.InputError
        If the file is not an aseleaf trajectory.
    """
    from ..calculator import fmax
    from ..io import load, read_frames
    from ..mesh import contact_report

    atoms = load(args.traj)
    _, n_frames = read_frames(args.traj, 0)
    calc = atoms.calc
    forces = atoms.get_forces()
    info = {
        "file": str(args.traj),
        "frames": n_frames,
        "n_atoms": len(atoms),
        "n_bonds": calc.lattice.n_bonds,
        "sheet": calc.parameters["sheet"],
        "metric": calc.parameters["metric"],
        "K": calc.parameters["K"],
        "period": float(atoms.cell[0, 0]) if atoms.pbc[0] else None,
        "energy": float(atoms.get_potential_energy()),
        "fmax": fmax(forces),
    }
    # contact, overlaps (atoms within 0.5 a of sheet 4 a away at rest), self_intersections
    # (crossing pairs of mid-surface triangles) and self_intersections_far (> 4 a apart at rest)
    info.update({k: v for k, v in contact_report(atoms).items() if not k.startswith("energy")})
    if args.stability or (args.stability is None and len(atoms) <= INFO_STABILITY_ATOMS):
        from ..stability import stability

        st = stability(atoms, k=3)
        info.update({"stability": "minimum" if st.minimum else "saddle",
                     "lambda_min": st.lowest, "lowest_eigenvalues": st.eigenvalues.tolist(),
                     "lowest_mode": st.lowest_mode(atoms)})
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        for k, v in info.items():
            print(f"{k:>9}: {v}")
    return 0
