"""Cost of the self-contact term (issue 14): energy + forces with contact on against off.

    python benchmarks/bench_contact.py                 # the Fig. 1 sheet: flat and its waves start
    python benchmarks/bench_contact.py --traj X.traj   # and a relaxed frame (Fig. Membrane_setup)
    python benchmarks/bench_contact.py --relax 200     # and 200 FIRE steps through aseleaf.relax
    python benchmarks/bench_contact.py --relax 200 --optimizer LeafLBFGS   # the figures' optimizer
    python benchmarks/bench_contact.py --sheets untouched   # one of flat, waves, untouched

Not a test: nothing here asserts a time. Every comparison is a ratio measured
in one process, with the load average printed beside it (this machine is
shared). The sheets, all the Fig. `Membrane_setup` sheet (600 × 60 × 2 =
72,000 atoms, √g_xx = 0.7 e^(−y/12) + 0.3 e^(−y/36), period 49):

* *flat*: as :mod:`bench_kernel` builds it, ``aseleaf.strip(600, 60, FIG1,
  period=49.0, origin="edge", noise=0.01)``: flat and compressed uniformly
  into λ, the edge 12-fold, so that near the edge every atom lies within
  a of atoms 4–12 a from it at rest. The contact term is busy there: this is
  its worst case, not a sheet that touches itself here and there;
* *waves*: the figure's own start (every row at its rest length on waves,
  :func:`aseleaf.starts.waves`), whose lobes already pass through each other;
* the last frame of ``--traj``;
* *untouched*: a sheet of the same size that touches nothing (√g_xx = 1,
  flat at rest, noise 0.01): what the term costs where it does nothing.

For each: ``atoms.get_forces()`` through the calculator with contact off;
with contact on while its Verlet lists are valid (the calls of a relaxation
in between refilters); one search of the list alone
(:func:`aseleaf.contact.far_pairs`) and one refilter of the working list;
the pairs in both lists and the overlapping atoms. ``--relax N`` runs N
steps through :func:`aseleaf.relax` from the same start with contact off and
on: the time per step with the optimizer, searches and refilters included.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_kernel import load_average, sheet, timings  # noqa: E402


def waves_start():
    """The figure's start (Setup FULL: waves 6/2 at the paper's metric, noise 0.01)."""
    from aseleaf.figures import membrane_setup as ms

    return ms._sheet(ms.FULL)


def evaluate(at, budget: float = 3.0) -> dict:
    """Energy + forces with contact off and on (list valid), and one rebuild, on ``at``."""
    from aseleaf import contact
    from aseleaf.calculator import LeafCalculator

    params = {**at.calc.todict(), "contact": None}
    off, on = at.copy(), at.copy()
    off.calc = LeafCalculator(**params)
    on.calc = LeafCalculator(**{**params, "contact": True})

    def call(a):
        a.positions[0, 2] += 1e-12  # a change, so ASE calculates; far below skin/2
        a.get_forces()

    t_off = timings(call, off, budget=budget)
    t_on = timings(call, on, budget=budget)
    term = on.calc.contact_term
    pos = np.ascontiguousarray(on.positions)
    cellx = np.array(on.cell[0]) if on.pbc[0] else np.zeros(3)
    p = term.params
    t_build = timings(lambda: contact.far_pairs(term, pos, cellx, p.radius + p.skin, p.exclusion),
                      budget=budget, calls=20)
    t_filter = timings(lambda: term._refilter(pos, cellx), budget=budget, calls=20)
    return {"off": t_off, "on": t_on, "rebuild": t_build, "refilter": t_filter,
            "pairs": len(term.i_p), "searched": len(term._searched[0]),
            "rebuilds": term.rebuilds, "overlaps": contact.overlaps(on),
            "e_contact": float(on.get_potential_energy() - off.get_potential_energy())}


def relax_steps(at, steps: int, optimizer: str = "FIRE") -> dict:
    """ms per step through aseleaf.relax, contact off then on, from the same start."""
    import aseleaf
    from aseleaf.calculator import LeafCalculator

    out = {}
    for label, c in (("off", None), ("on", True)):
        a = at.copy()
        a.calc = LeafCalculator(**{**at.calc.todict(), "contact": c})
        t0 = time.perf_counter()
        r = aseleaf.relax(a, fmax=1e-9, steps=steps, optimizer=optimizer, progress=False)
        out[label] = 1e3 * (time.perf_counter() - t0) / max(r.steps, 1)
        if c:
            out["rebuilds"] = a.calc.contact_term.rebuilds
            out["refilters"] = a.calc.contact_term.refilters
    return out


def lines_for(name: str, at, relax: int, optimizer: str = "FIRE") -> list[str]:
    r = evaluate(at)
    (a_off, m_off), (a_on, m_on), (b, mb) = r["off"], r["on"], r["rebuild"]
    fa, fm = r["refilter"]
    out = [f"--- {name}: {len(at)} atoms, {r['pairs']:,} pairs in the working list "
           f"(r < r_c + skin/4; {r['searched']:,} searched, r < r_c + skin), "
           f"{r['overlaps']:,} overlapping atoms, E_contact = {r['e_contact']:.6g} "
           f"({load_average()})",
           f"{'':34}{'fastest':>9}{'median':>10}",
           f"{'energy + forces, contact off':34}{a_off * 1e3:7.3f}ms{m_off * 1e3:8.3f}ms",
           f"{'energy + forces, contact on':34}{a_on * 1e3:7.3f}ms{m_on * 1e3:8.3f}ms   "
           f"ratio {a_on / a_off:5.2f}x ({m_on / m_off:5.2f}x of the medians)",
           f"{'one rebuild of the list':34}{b * 1e3:7.1f}ms{mb * 1e3:8.1f}ms   "
           f"= {b / a_off:5.1f} calls without contact",
           f"{'one refilter of the working list':34}{fa * 1e3:7.3f}ms{fm * 1e3:8.3f}ms   "
           f"= {fa / a_off:5.1f} calls without contact"]
    if relax:
        s = relax_steps(at, relax, optimizer)
        out.append(f"{relax} {optimizer} steps (aseleaf.relax): {s['off']:.2f} ms/step off, "
                   f"{s['on']:.2f} ms/step on, ratio {s['on'] / s['off']:.2f}x, "
                   f"{s['rebuilds']} searches, {s['refilters']} refilters ({load_average()})")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--traj", type=Path, help="a trajectory whose last frame is also measured")
    p.add_argument("--relax", type=int, default=0, help="relaxation steps per sheet (0: none)")
    p.add_argument("--optimizer", default="FIRE", help="for --relax (default FIRE)")
    p.add_argument("--sheets", nargs="*", default=["flat", "waves", "untouched"],
                   choices=["flat", "waves", "untouched"],
                   help="which sheets (default all; waves takes 25 s to build)")
    a = p.parse_args(argv)
    import aseleaf

    sheet(8, 4).get_forces()  # the compiled code from the cache, outside the timings
    warm = aseleaf.strip(16, 4, "1", period=5.0, noise=0.2, contact=True)
    warm.get_forces(), warm.get_stress()
    todo = []
    if "flat" in a.sheets:
        todo.append(("flat Fig. 1 sheet (bench_kernel's)", sheet(600, 60)))
    if "waves" in a.sheets:
        todo.append(("waves start of Fig. Membrane_setup", waves_start()))
    if "untouched" in a.sheets:
        todo.append(("untouched sheet (√g_xx = 1, flat at rest)",
                     sheet(600, 60, metric="1", period=600.0)))
    if a.traj:
        todo.append((f"last frame of {a.traj}", aseleaf.load(a.traj)))
    for name, at in todo:
        print("\n".join(lines_for(name, at, a.relax, a.optimizer)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
