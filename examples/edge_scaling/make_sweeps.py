"""Write the sweep files of the edge-scaling study (issue 24): edge_t, edge_s and edge_ell.

    python examples/edge_scaling/make_sweeps.py        # rewrites the three .toml files

Every point is an x-periodic strip with the edge at y = 0 stretched by s and
relaxing to rest over ℓ, √g_xx = 1 + (s − 1)e^(−y/ℓ) (metric kind "edge"). Its
size is set by ℓ, so that sheets of one s and thickness are alike in units of
ℓ: nx = 32ℓ/a columns (the period λ = nx·a·√g_xx(y_far): the far row at rest, as
in Fig. `Membrane_setup`) and ny rows spanning at least 5ℓ. Each point starts
from 6 wave starts (:func:`aseleaf.starts.waves`, one term A e^(−y/ℓ)) around
the wave number of Eq. `wavelength`, m = 2, 3, 4, 5, 6, 8 waves a period for
s = 2 (:func:`starts`), the seed of their phases and noise m; its rows record
the energies E(m) whose minimum gives the preferred wavelength.
LeafLBFGS relaxes each to fmax 1e-4, steps off any saddle it ends on along the
negative mode and relaxes again (``relax.escape``, up to 5 times), and the sweep
records λ_min of the Hessian of the end state (``[sweep] stability = true``) to
flag the saddles left.

The three files share one database, and a point in two of them runs once:

    aseleaf sweep examples/edge_scaling/edge_t.toml   --db edge.db   # layers 2, 3, 4, 6 at ℓ = 4, 8
    aseleaf sweep examples/edge_scaling/edge_s.toml   --db edge.db   # s = 1.5, 2, 3 at ℓ = 4, 8
    aseleaf sweep examples/edge_scaling/edge_ell.toml --db edge.db   # ℓ = 2, 4, 8, 16
    aseleaf sweep examples/edge_scaling/edge_box.toml --db edge.db   # ℓ = 4, period 64ℓ
"""

from __future__ import annotations

import math
from pathlib import Path

from aseleaf.lattice import ROW

HERE = Path(__file__).parent
PERIOD_PER_ELL = 32  # nx / ℓ
WIDTH_PER_ELL = 5    # the rows span at least 5ℓ
#: the starts' waves a period, as fractions of m_paper = P·s/(4πℓ), the wave number of
#: Eq. `wavelength` (λ = 4πℓ/s): 2, 3, 4, 5, 6, 8 for s = 2 (thick sheets end in fewer)
START_FRACTIONS = (0.4, 0.6, 0.8, 1.0, 1.2, 1.6)
SWEEPS = {
    "edge_t": {"layers": (2, 3, 4, 6), "ell": (4.0, 8.0), "s": (2.0,)},
    "edge_s": {"layers": (2,), "ell": (4.0, 8.0), "s": (1.5, 2.0, 3.0)},
    "edge_ell": {"layers": (2,), "ell": (2.0, 4.0, 8.0, 16.0), "s": (2.0,)},
    # the same sheets twice as long: is λ the sheet's own, or the period's?
    "edge_box": {"layers": (2, 3, 4, 6), "ell": (4.0,), "s": (2.0,), "period_per_ell": 64,
                 "fractions": (0.2, 0.3, 0.4, 0.6, 0.8, 1.0)},
}

HEADER = '''# {name}: written by examples/edge_scaling/make_sweeps.py (its docstring); do not edit.
# The edge-scaling study of issue 24: {what}.
#
#     aseleaf sweep examples/edge_scaling/{name}.toml --db edge.db
#
[sheet]
geometry = "strip"
origin = "edge"          # y = 0 is the stretched edge

[metric]
kind = "edge"            # sqrt(g_xx) = 1 + (s - 1) exp(-y/ell)
s = 2.0
ell = 8.0

[relax]
optimizer = "LeafLBFGS"
fmax = 1e-4
steps = 200000
initial = "waves"
noise = 1e-3
traj_interval = 10000    # the trajectories are not measured; keep them small
escape = true            # at a saddle, step off along the negative mode and relax again

[sweep]
name = "{name}"
stability = true
'''


def size(ell: float, s: float, period_per_ell: float = PERIOD_PER_ELL
         ) -> tuple[int, int, float]:
    """(nx, ny, period) of the sheet for decay length ``ell`` (units of a)."""
    nx = int(round(period_per_ell * ell))
    ny = int(math.ceil(WIDTH_PER_ELL * ell / ROW)) + 1
    y_far = (ny - 1) * ROW
    return nx, ny, nx * (1.0 + (s - 1.0) * math.exp(-y_far / ell))


def starts(s: float, period_per_ell: float = PERIOD_PER_ELL,
           fractions: tuple[float, ...] = START_FRACTIONS) -> list[int]:
    """The m of the wave starts for edge stretch ``s`` (:data:`START_FRACTIONS`)."""
    m_paper = period_per_ell * s / (4 * math.pi)
    return sorted({max(1, round(f * m_paper)) for f in fractions})


def points(spec: dict) -> dict[str, list]:
    """The zip lists of one sweep: every (layers, ℓ, s, start) of ``spec``."""
    cols: dict[str, list] = {k: [] for k in (
        "sheet.layers", "sheet.nx", "sheet.ny", "sheet.period", "metric.s", "metric.ell",
        "start.modes", "relax.seed")}
    for layers in spec["layers"]:
        for ell in spec["ell"]:
            for s in spec["s"]:
                box = spec.get("period_per_ell", PERIOD_PER_ELL)
                nx, ny, period = size(ell, s, box)
                for m in starts(s, box, spec.get("fractions", START_FRACTIONS)):
                    for key, v in zip(cols, (layers, nx, ny, round(period, 10), s, ell,
                                             [[m, 1.0, ell]], m), strict=True):
                        cols[key].append(v)
    return cols


def _toml(v) -> str:
    return repr(v).replace("'", '"')


def write(name: str, spec: dict) -> Path:
    what = ", ".join(f"{k} {' '.join(map(str, v)) if isinstance(v, tuple) else v}"
                     for k, v in spec.items())
    lines = [HEADER.format(name=name, what=what), "[sweep.zip]"]
    lines += [f'"{k}" = {_toml(v)}' for k, v in points(spec).items()]
    path = HERE / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


if __name__ == "__main__":
    for name, spec in SWEEPS.items():
        print(write(name, spec))
