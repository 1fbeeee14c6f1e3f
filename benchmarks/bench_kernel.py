"""Speed and scale of Eq. `energy2` (issue 11), printed in one run.

    python benchmarks/bench_kernel.py             # ratios on the Fig. 1 sheet + scaling table
    python benchmarks/bench_kernel.py --ratios    # the ratios only (quiet, then other core busy)
    python benchmarks/bench_kernel.py --scaling   # the scaling table only (resumes; see --out)

Not a test: nothing here asserts a time. This machine is shared, so every
comparison is a ratio measured in one process, with the load average printed
beside it.

**Ratios** on the Fig. `Membrane_setup` sheet (600 × 60 × 2 = 72,000 atoms,
√g_xx = 0.7 e^(−y/12) + 0.3 e^(−y/36), origin at the edge, period 49), best
of many runs each:

* *kernel*: the project's stencil (:func:`aseleaf.kernels.stencil.stencil_rows`) as
  the calculator calls it, serial and on two threads;
* *LeafCalculator*: ``atoms.get_forces()`` through ASE (its state copies and
  comparisons included);
* *plain loop*: :func:`plain_loop`, one serial Numba pass over the
  (i, j, shift, rest²) arrays scattered into the gradient;
* *NumPy*: :func:`aseleaf.kernels.nearest_image.energy_forces_numpy`;
* *copy*: :func:`copy_minimal`, a copy of the kernel's minimal bytes
  (positions in, forces out, the rest-length table).

Each is timed on a quiet core and again with the other core kept busy by a
spinning process (``--no-load`` skips that).

**Scaling**: sheets of 10³ … 10⁷ atoms (two layers, nx = 10·ny, the Fig. 1
metric stretched with the width: ℓ = 0.2·ny and 0.6·ny, period 49·nx/600),
each built and evaluated in its own subprocess so that peak RSS
(``ru_maxrss``) is that sheet's alone: the lattice (positions, bond arrays,
rest lengths), then the sheet (``aseleaf.strip``), then the evaluation
(kernel, and ``get_forces`` through ASE); bytes per atom count the NumPy
buffers the built sheet holds (Atoms + calculator). Rows are appended to ``--out`` (JSON
lines) as they finish; a stopped run resumes where it left off. ``--plot``
draws the table (log-log) to examples/output/scaling.png.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = HERE / "output" / "scaling.jsonl"
PLOT = ROOT / "examples" / "output" / "scaling.png"
FIG1 = "0.7*exp(-y/12) + 0.3*exp(-y/36)"
SIZES = (1_000, 10_000, 100_000, 1_000_000, 3_000_000, 10_000_000)


@njit(cache=True)
def plain_loop(pos, cellx, i_b, j_b, shift_b, rest2_b, forces):  # pragma: no cover - numba
    """The reference: Σ d_b² and forces by one serial pass over the bond arrays (scatter)."""
    forces[:] = 0.0
    e = 0.0
    for b in range(len(i_b)):
        i, j, s = i_b[b], j_b[b], shift_b[b]
        ux = pos[j, 0] - pos[i, 0] + s * cellx[0]
        uy = pos[j, 1] - pos[i, 1] + s * cellx[1]
        uz = pos[j, 2] - pos[i, 2] + s * cellx[2]
        d = ux * ux + uy * uy + uz * uz - rest2_b[b]
        e += d * d
        forces[i, 0] += d * ux
        forces[i, 1] += d * uy
        forces[i, 2] += d * uz
        forces[j, 0] -= d * ux
        forces[j, 1] -= d * uy
        forces[j, 2] -= d * uz
    return e


def copy_minimal(pos, forces, rest, rest_out):
    """The bytes the kernel cannot avoid: positions read, forces written, the rest table read."""
    np.copyto(forces, pos)
    np.copyto(rest_out, rest)


def timings(f, *args, budget=2.0, calls=400):
    """(fastest, median) single-call time of f (s), over up to ``calls`` calls or ``budget`` s.

    The fastest call is the one nothing preempted: it compares kernels run
    minutes apart on a shared machine. The median is what a long run sees
    when the cores are shared (threads that wait for a busy core show there).
    """
    f(*args)
    out, t_end = [], time.perf_counter() + budget
    for _ in range(calls):
        t0 = time.perf_counter()
        f(*args)
        t1 = time.perf_counter()
        out.append(t1 - t0)
        if t1 > t_end:
            break
    return min(out), float(np.median(out))


def best(f, *args, **kw):
    """The fastest single call of f (s); see :func:`timings`."""
    return timings(f, *args, **kw)[0]


def load_average() -> str:
    return "load average " + ", ".join(open("/proc/loadavg").read().split()[:3])


def sheet(nx: int, ny: int, metric: str = FIG1, period: float = 49.0, noise: float = 0.01):
    import aseleaf

    return aseleaf.strip(nx, ny, metric, period=period, origin="edge", noise=noise)


class Kernels:
    """The project kernel (serial and threaded) and the baselines, on one sheet."""

    def __init__(self, at):
        from aseleaf import kernels

        self.k, self.at, self.calc = kernels, at, at.calc
        at.get_forces()
        lat, s = self.calc.lattice, self.calc.lattice.spec
        self.lat, self.s = lat, s
        self.pos = np.ascontiguousarray(at.positions)
        self.cellx = np.array(at.cell[0])
        self.forces = np.empty_like(self.pos)
        self.bonds = (lat.i_b, lat.j_b, lat.shift_b, lat.rest2_b)
        self.row_buf = np.empty((2, 3, 3 * s.layers * (s.nx + 2)))
        self.out = np.zeros((2, 3))
        self.rest_out = np.empty_like(lat.rest)

    def kernel(self):
        s = self.s
        self.k.stencil_rows(self.pos, self.cellx, s.nx, s.ny, s.layers, s.periodic, self.lat.rest,
                            self.lat.width, 2.0, self.forces, self.row_buf[0], 0, s.ny,
                            self.out[0])

    def kernel2(self):
        s = self.s
        self.k.stencil_parallel(self.pos, self.cellx, s.nx, s.ny, s.layers, s.periodic,
                                self.lat.rest, self.lat.width, 2.0, self.forces, self.row_buf,
                                self.out)

    def calculator(self):
        self.at.positions[0, 2] += 1e-12  # a change, so ASE calculates
        self.at.get_forces()

    def plain(self):
        plain_loop(self.pos, self.cellx, *self.bonds, self.forces)

    def numpy(self):
        self.k.energy_forces_numpy(self.pos, self.cellx, *self.bonds)

    def copy(self):
        copy_minimal(self.pos, self.forces, self.lat.rest, self.rest_out)

    def check(self):
        """The kernel's forces equal the twin's (so the timings compare equal work)."""
        self.kernel()
        e, f, _ = self.k.energy_forces_numpy(self.pos, self.cellx, *self.bonds)
        assert np.abs(self.forces - f).max() <= 1e-11 * np.abs(f).max()


def ratios(busy: bool) -> list[str]:
    from numba import set_num_threads

    set_num_threads(2)
    sheet(8, 4).get_forces()  # load the compiled code from the cache outside the timing
    t0 = time.perf_counter()
    at = sheet(600, 60)
    t_build = time.perf_counter() - t0
    kr = Kernels(at)
    kr.check()
    lines = [f"Fig. 1 sheet built (aseleaf.strip: lattice, calculator, Atoms) in {t_build:.3f} s "
             f"({load_average()})"]
    for label, spin in (("quiet", False), ("other core busy", True)):
        if spin and not busy:
            continue
        spinner = (subprocess.Popen([sys.executable, "-c", "while True: pass"]) if spin
                   else None)
        try:
            time.sleep(0.5 if spin else 0.0)
            before = load_average()
            t = {name: timings(getattr(kr, name)) for name in
                 ("kernel", "kernel2", "calculator", "plain", "copy")}
            t["numpy"] = timings(kr.numpy, budget=6.0, calls=30)
            after = load_average()
        finally:
            if spinner is not None:
                spinner.kill()
                spinner.wait()
        lines += [f"--- Fig. 1 sheet, {len(at)} atoms, {kr.lat.n_bonds} bonds, {label} "
                  f"({before}; after: {after})",
                  f"{'':22}{'fastest':>9}{'median':>10}   ratios of the fastest (of the medians)"]
        k, km = t["kernel"]

        def row(name, text, ratio, t=t, k=k, km=km):
            a, m = t[name]
            return f"{text:22}{a * 1e3:7.3f}ms{m * 1e3:8.3f}ms   {ratio(a, m, k, km)}"

        lines += [
            row("kernel", "kernel, serial", lambda a, m, k, km: ""),
            row("kernel2", "kernel, 2 threads",
                lambda a, m, k, km: f"{a / k:5.2f}x ({m / km:5.2f}x) the serial kernel"),
            row("calculator", "LeafCalculator",
                lambda a, m, k, km: f"{a / k:5.2f}x ({m / km:5.2f}x) the kernel (ASE get_forces)"),
            row("plain", "plain serial loop",
                lambda a, m, k, km: f"kernel = {k / a:5.2f}x ({km / m:5.2f}x) the plain loop"),
            row("numpy", "NumPy",
                lambda a, m, k, km: f"kernel is {a / k:5.1f}x ({m / km:5.1f}x) faster"),
            row("copy", "copy of minimal bytes",
                lambda a, m, k, km: f"kernel = {k / a:5.2f}x ({km / m:5.2f}x) the copy")]
    return lines


# ---------------------------------------------------------------------------
# Scaling
# ---------------------------------------------------------------------------
def shape(n_atoms: int) -> tuple[int, int]:
    """(nx, ny) of a two-layer sheet of about n_atoms with nx = 10·ny."""
    ny = max(2, round(math.sqrt(n_atoms / 20)))
    return 10 * ny, ny


def _nbytes(*objs) -> int:
    """Bytes of the distinct NumPy buffers held (directly or in dicts/Atoms) by objs."""
    seen, total = set(), 0

    def add(a):
        nonlocal total
        base = a if a.base is None else a.base
        if isinstance(base, np.ndarray) and id(base) not in seen:
            seen.add(id(base))
            total += base.nbytes

    for o in objs:
        values = o.values() if isinstance(o, dict) else vars(o).values()
        for v in values:
            inner = (v.values() if isinstance(v, dict) else v if isinstance(v, tuple | list)
                     else (v,))
            for w in inner:
                if isinstance(w, np.ndarray):
                    add(w)
    return total


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def one(n_atoms: int) -> dict:
    """Build and evaluate one sheet (in this process): the scaling table's row.

    First the lattice alone (positions, the bond arrays and their rest lengths
    under an expression metric, as the issue's target counts them), then the
    sheet as users make it (``aseleaf.strip``: Atoms and calculator), then the
    evaluation. ru_maxrss is read after each stage.
    """
    from aseleaf import metric as M
    from aseleaf.lattice import SheetSpec, build_lattice

    nx, ny = shape(n_atoms)
    text = f"0.7*exp(-y/{0.2 * ny:g}) + 0.3*exp(-y/{0.6 * ny:g})"
    spec = SheetSpec(nx=nx, ny=ny, period=49.0 * nx / 600, origin="edge")
    warm = sheet(8, 4, text, period=7.0)  # load the compiled kernels outside the timings
    warm.get_forces()
    _ = warm.calc.lattice.rest2_b, warm.calc.lattice.i_b
    t0 = time.perf_counter()
    lat = build_lattice(spec, M.Expression(text))
    parts = (lat.material_i3, lat.i_b, lat.j_b, lat.shift_b, lat.rest2_b)
    t_lattice = time.perf_counter() - t0
    n_bonds, peak_lattice = len(parts[1]), _peak_mb()
    del parts, lat
    t0 = time.perf_counter()
    at = sheet(nx, ny, text, period=spec.period)
    t_sheet = time.perf_counter() - t0
    at.get_forces()
    held = _nbytes(at.arrays, at.calc, at.calc.atoms.arrays, at.calc.lattice, at.calc.results)
    t_eval = best(lambda: (at.positions.__setitem__((0, 2), at.positions[0, 2] + 1e-12),
                           at.get_forces()), budget=3.0, calls=50)
    kr = Kernels(at)
    t_kernel = best(kr.kernel, budget=3.0, calls=200)
    return {"atoms": len(at), "nx": nx, "ny": ny, "bonds": n_bonds,
            "lattice_s": t_lattice, "lattice_peak_mb": peak_lattice, "sheet_s": t_sheet,
            "peak_rss_mb": _peak_mb(), "eval_ms": t_eval * 1e3, "kernel_ms": t_kernel * 1e3,
            "ns_per_atom": t_kernel * 1e9 / len(at), "bytes_per_atom": held / len(at),
            "load": load_average()}


def scaling(out: Path, sizes=SIZES) -> list[dict]:
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = [json.loads(line) for line in out.read_text().splitlines()] if out.exists() else []
    done = {r["target"] for r in rows}
    for n in sizes:
        if n in done:
            continue
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        proc = subprocess.run([sys.executable, __file__, "--one", str(n)], capture_output=True,
                              text=True, env=env)
        if proc.returncode != 0:
            print(f"N = {n}: failed\n{proc.stderr[-2000:]}", file=sys.stderr)
            break
        row = {"target": n, **json.loads(proc.stdout.strip().splitlines()[-1])}
        with open(out, "a") as fh:
            fh.write(json.dumps(row) + "\n")
        rows.append(row)
        print(format_row(row), file=sys.stderr, flush=True)
    return rows


HEADER = (f"{'atoms':>10} {'bonds':>10} {'lattice s':>9} {'(peak MB)':>9} {'sheet s':>8} "
          f"{'peak MB':>8} {'eval ms':>9} {'kernel ms':>9} {'ns/atom':>8} {'B/atom':>7}  "
          "load average")


def format_row(r: dict) -> str:
    return (f"{r['atoms']:>10,} {r['bonds']:>10,} {r['lattice_s']:9.2f} "
            f"{r['lattice_peak_mb']:9.0f} {r['sheet_s']:8.2f} {r['peak_rss_mb']:8.0f} "
            f"{r['eval_ms']:9.2f} {r['kernel_ms']:9.2f} {r['ns_per_atom']:8.1f} "
            f"{r['bytes_per_atom']:7.1f}  {r['load'].removeprefix('load average ')}")


def plot(rows: list[dict], path: Path = PLOT) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = sorted(rows, key=lambda r: r["atoms"])
    n = np.array([r["atoms"] for r in rows], dtype=float)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    ax[0].loglog(n, [r["lattice_s"] for r in rows], "o-", label="lattice build (s)")
    ax[0].loglog(n, [r["sheet_s"] for r in rows], "v-", label="aseleaf.strip (s)")
    ax[0].loglog(n, [r["kernel_ms"] / 1e3 for r in rows], "s-", label="kernel eval (s)")
    ax[0].loglog(n, [r["eval_ms"] / 1e3 for r in rows], "^-", label="get_forces via ASE (s)")
    ax[0].loglog(n, [r["peak_rss_mb"] / 1e3 for r in rows], "d-", label="peak RSS (GB)")
    ax[0].set_xlabel("atoms")
    ax[0].legend()
    ax[0].grid(True, which="both", alpha=0.3)
    ax[1].loglog(n, [r["ns_per_atom"] for r in rows], "s-", label="kernel ns per atom")
    ax[1].loglog(n, [r["bytes_per_atom"] for r in rows], "o-", label="bytes per atom (built)")
    ax[1].set_xlabel("atoms")
    ax[1].legend()
    ax[1].grid(True, which="both", alpha=0.3)
    fig.suptitle("aseleaf: O(N) lattice and stencil kernel (2 layers, nx = 10 ny)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ratios", action="store_true", help="the Fig. 1 ratios only")
    p.add_argument("--scaling", action="store_true", help="the scaling table only")
    p.add_argument("--no-load", action="store_true", help="skip the other-core-busy ratios")
    p.add_argument("--out", type=Path, default=OUT, help="scaling checkpoint (JSON lines)")
    p.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    p.add_argument("--plot", action="store_true", help="plot the scaling table")
    p.add_argument("--one", type=int, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.one:
        print(json.dumps(one(a.one)))
        return 0
    both = not (a.ratios or a.scaling)
    if a.ratios or both:
        print("\n".join(ratios(busy=not a.no_load)), flush=True)
    if a.scaling or both:
        print(HEADER, flush=True)
        rows = scaling(a.out, a.sizes)
        print("\n".join(format_row(r) for r in sorted(rows, key=lambda r: r["atoms"])))
        if a.plot or both:
            print("plot:", plot(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
