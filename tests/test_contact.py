"""Self-contact (aseleaf.contact): forces, stress, invariances, the Verlet list, the API,
configs, and the mesh's self-intersection check."""

import dataclasses
import json

import numpy as np
import pytest
from ase.io import write

import aseleaf
from aseleaf import contact, mesh
from aseleaf import metric as M
from aseleaf.calculator import LeafCalculator
from aseleaf.cli import main
from aseleaf.errors import InputError
from aseleaf.kernels.grid import unwrap

try:  # ase >= 3.24
    from ase.calculators.fd import calculate_numerical_forces, calculate_numerical_stress
except ImportError:  # ase 3.23
    def calculate_numerical_forces(atoms, eps):
        return atoms.calc.calculate_numerical_forces(atoms, d=eps)

    def calculate_numerical_stress(atoms, eps, voigt):
        return atoms.calc.calculate_numerical_stress(atoms, d=eps, voigt=voigt)


#: a contact that is busy on the crumpled test sheets: wide radius, short exclusion
BUSY = {"radius": 1.3, "exclusion": 2.5, "skin": 0.4}
RANDOM_METRIC = M.Tensor(gxx="(1.1 + 0.05*sin(2*pi*x/16) - 0.02*y)**2", gxy="0.03*cos(y)",
                         gyy="1 + 0.01*y*y")


def _crumpled(kind, contact_=BUSY, seed=0):
    """A sheet squeezed or rolled tight, so that parts far apart at rest touch."""
    rng = np.random.default_rng(seed)
    if kind == "periodic":
        at = aseleaf.strip(16, 4, RANDOM_METRIC, period=5.0, contact=contact_)
    elif kind == "tiny period":  # λ below the cutoff: an atom meets its own images
        at = aseleaf.strip(16, 4, "1", period=1.2, contact=contact_)
    elif kind == "free":
        at = aseleaf.strip(16, 4, "1 - y/20", layers=3, contact=contact_)
        at.positions[:, 0] *= 0.3
    else:
        at = aseleaf.cylinder(20, 4, M.Inverse(0.1), contact=contact_)
        at.positions[:, :2] *= 0.45
    at.positions += 0.2 * rng.standard_normal(at.positions.shape)
    return at


def _bare(at):
    """The same sheet and positions without the contact term."""
    b = at.copy()
    b.calc = LeafCalculator(**{**at.calc.todict(), "contact": None})
    return b


def brute_force_energy(at):
    """E_c by every pair and image (O(N²)): the reference for the Verlet list."""
    calc, p = at.calc, at.calc.parameters["contact"]
    spec, X, g = calc.lattice.spec, calc.lattice.material_i3, calc.contact_term.g_i3
    c = np.asarray(at.cell[0]) if at.pbc[0] else np.zeros(3)
    P = at.positions.copy()
    if c @ c > 0:
        unwrap(at.positions, c, spec.nx, spec.ny, spec.layers, P)
    images = range(-4, 5) if c @ c > 0 else [0]
    E = 0.0
    for i in range(len(P)):
        for k in images:
            u = P + k * c - P[i]
            d = X - X[i]
            if c @ c > 0:
                d[:, 0] += k * spec.material_length
            elif spec.periodic:
                d[:, 0] -= spec.material_length * np.round(d[:, 0] / spec.material_length)
            gm = 0.5 * (g + g[i])
            D2 = gm[:, 0] * d[:, 0]**2 + 2 * gm[:, 1] * d[:, 0] * d[:, 1] + gm[:, 2] * d[:, 1]**2
            D2 += d[:, 2]**2
            r2 = (u * u).sum(1)
            j = np.arange(len(P))
            on = (r2 < p["radius"]**2) & (D2 > p["exclusion"]**2) & ((j > i) | ((j == i) & (k > 0)))
            E += ((r2[on] - p["radius"]**2)**2).sum()
    return p["stiffness"] * calc.parameters["K"] / (2 * spec.a) * E


KINDS = ["periodic", "tiny period", "free", "cylinder"]


@pytest.mark.parametrize("kind", KINDS)
def test_energy_matches_brute_force(kind):
    at = _crumpled(kind)
    e_c = at.get_potential_energy() - _bare(at).get_potential_energy()
    assert e_c > 1.0  # contacts are active
    assert e_c == pytest.approx(brute_force_energy(at), rel=1e-10)
    assert at.get_potential_energies().sum() == pytest.approx(at.get_potential_energy(),
                                                              rel=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_forces_are_minus_the_energy_gradient(kind):
    """Central differences, step 1e-6, to 2e-7·max|F|, with the contact forces a large part
    of the whole (the term is C¹ at r_c, so the differences across it are O(h))."""
    at = _crumpled(kind)
    f = at.get_forces()
    f_contact = f - _bare(at).get_forces()
    assert np.abs(f_contact).max() > 0.1 * np.abs(f).max()
    np.testing.assert_allclose(f, calculate_numerical_forces(at, eps=1e-6),
                               atol=2e-7 * np.abs(f).max())


@pytest.mark.parametrize("kind", ["periodic", "tiny period", "free"])
def test_stress_equals_cell_derivative(kind):
    at = _crumpled(kind)
    s = at.get_stress(voigt=False)
    s_contact = s - _bare(at).get_stress(voigt=False)
    assert np.abs(s_contact).max() > 0.1 * np.abs(s).max()
    num = calculate_numerical_stress(at, eps=1e-6, voigt=False)
    np.testing.assert_allclose(s, num, atol=1e-7 * np.abs(s).max() + 1e-12)


@pytest.mark.parametrize("make", [
    lambda c: aseleaf.strip(12, 5, RANDOM_METRIC, period=10.5, noise=0.15, contact=c),
    lambda c: aseleaf.strip(9, 4, "1 - y/30", layers=3, noise=0.15, contact=c),
    lambda c: aseleaf.cylinder(12, 4, M.Inverse(0.1), noise=0.15, contact=c),
    # √g_xx = 0.2: at rest atoms 4 columns apart are 0.8 a apart, but 0.8 a at rest too
    lambda c: aseleaf.strip(60, 6, "0.2", period=12.0, noise=0.01, contact=c),
], ids=["periodic", "free", "cylinder", "dense metric"])
def test_energy_unchanged_exactly_where_nothing_touches(make):
    on, off = make(True), make(None)
    assert on.calc.parameters["contact"] == contact.resolve(True)
    assert off.calc.parameters["contact"] is None
    assert contact.overlaps(on) == 0
    for name in ("get_potential_energy", "get_forces", "get_stress", "get_potential_energies"):
        a, b = getattr(on, name)(), getattr(off, name)()
        assert np.array_equal(a, b), name  # bit for bit: nothing is added where nothing touches


def test_contact_absent_is_todays_calculator():
    at = aseleaf.strip(12, 5, "1 - y/30", period=10.5, noise=0.1)
    params = {k: v for k, v in at.calc.todict().items() if k != "contact"}
    for c in ({}, {"contact": None}, {"contact": False}):
        calc = LeafCalculator(**params, **c)
        assert calc.parameters["contact"] is None and calc.contact_term is None
        b = at.copy()
        b.calc = calc
        assert b.get_potential_energy() == at.get_potential_energy()
        assert np.array_equal(b.get_forces(), at.get_forces())


@pytest.mark.parametrize("kind", ["periodic", "free", "cylinder"])
def test_invariant_under_translation_and_rotation(kind, check_rigid_motions):
    check_rigid_motions(_crumpled(kind), fresh_calculator=True)


@pytest.mark.parametrize("kind", ["periodic", "tiny period"])
def test_invariant_under_period_shifts_and_wrap(kind, check_period_shifts):
    check_period_shifts(_crumpled(kind))


def test_neighbour_list_is_rebuilt_when_atoms_move_more_than_half_the_skin():
    """Steps of 0.2 a (skin/2 = 0.25 a) bring two halves of a strip together: the list is
    rebuilt every second step, and each energy is that of a fresh calculator."""
    c = {"skin": 0.5}
    at = aseleaf.strip(30, 4, "1", contact=c)
    top = at.get_array("material")[:, 0] >= 15
    at.positions[top, 0] -= 15.0
    at.positions[top, 2] += 4.0  # the upper half 4 a above the lower: nothing touches
    term = at.calc.contact_term
    energies = []
    for step in range(14):
        e = at.get_potential_energy()
        fresh = at.copy()
        fresh.calc = LeafCalculator(**at.calc.todict())
        assert e == pytest.approx(fresh.get_potential_energy(), rel=1e-12, abs=1e-12)
        energies.append(e - _bare(at).get_potential_energy())
        assert term.rebuilds == 1 + step // 2
        at.positions[top, 2] -= 0.2
    assert energies[0] == 0.0 and energies[-1] > 1.0


def test_small_moves_keep_the_list():
    at = _crumpled("periodic")
    at.get_potential_energy()
    term = at.calc.contact_term
    at.positions += 0.19 * np.array([1.0, 0.0, 0.0])  # a rigid move: every atom 0.19 < 0.2
    fresh = at.copy()
    fresh.calc = LeafCalculator(**at.calc.todict())
    assert at.get_potential_energy() == pytest.approx(fresh.get_potential_energy(), rel=1e-12)
    assert term.rebuilds == 1 and term.refilters == 2  # 0.19 > skin/8: the working list
    at.cell[0, 0] *= 1.001  # a new cell: rebuilt
    at.get_potential_energy()
    assert term.rebuilds == 2


def test_tiny_moves_keep_the_working_list():
    at = _crumpled("periodic")
    at.get_potential_energy()
    term = at.calc.contact_term
    at.positions[3] += [0.0, 0.0, 0.049]  # below skin/8 = 0.05
    at.get_potential_energy()
    assert (term.rebuilds, term.refilters) == (1, 1)


def test_moves_since_the_search_add_up_across_refilters():
    """Atoms A and B far apart at rest, 1.51 a apart in space: just outside the searched
    list (r_c + skin = 1.5). 0.2 a each towards the other (refiltered: both within skin/2),
    then 0.06 a more (under skin/8 since the refilter, but 0.26 > skin/2 since the search):
    0.99 a apart, in contact, so the lists are searched again."""
    at = aseleaf.strip(30, 4, "1", contact={"skin": 0.5})
    top = at.get_array("material")[:, 0] >= 15
    at.positions[top, 0] -= 15.0
    at.positions[top, 2] += 4.0
    a = int(np.argmax(np.where(~top, at.positions[:, 2], -np.inf)))
    b = int(np.flatnonzero(top)[0])
    at.positions[b] = at.positions[a] + [0.0, 0.0, 1.51]
    term = at.calc.contact_term
    for step in (0.0, 0.2, 0.06):
        at.positions[a, 2] += step
        at.positions[b, 2] -= step
        fresh = at.copy()
        fresh.calc = LeafCalculator(**at.calc.todict())
        assert at.get_potential_energy() == pytest.approx(fresh.get_potential_energy(),
                                                          rel=1e-12, abs=1e-12)
    assert at.get_potential_energy() - _bare(at).get_potential_energy() > 1e-5
    assert (term.rebuilds, term.refilters) == (2, 3)


@pytest.mark.parametrize("kind", ["periodic", "cylinder"])
def test_random_walk_matches_a_fresh_calculator_at_every_step(kind):
    """Steps of 0–0.09 a per atom, some below skin/8, some past it, adding up past skin/2:
    every energy and force is that of a fresh calculator, through refilters and rebuilds."""
    at = _crumpled(kind)
    term = at.calc.contact_term
    rng = np.random.default_rng(3)
    for _ in range(30):
        e, f = at.get_potential_energy(), at.get_forces()
        fresh = at.copy()
        fresh.calc = LeafCalculator(**at.calc.todict())
        assert e == pytest.approx(fresh.get_potential_energy(), rel=1e-12, abs=1e-12)
        assert np.abs(f - fresh.get_forces()).max() < 1e-9
        size = rng.choice([0.01, 0.03, 0.09])
        at.positions += size * rng.uniform(-1, 1, at.positions.shape) / np.sqrt(3)
    assert 1 < term.rebuilds < term.refilters < 30


def _spiral(contact_, R=8.0, nx=76, ny=4, pitch=0.3, seed=0):
    """A free strip coiling in its plane (√g_xx = 1 − y/R) laid as 1.5 turns of a helix whose
    pitch, 0.3 a, is less than its thickness: the turns pass through each other."""
    at = aseleaf.strip(nx, ny, f"1 - y/{R}", contact=contact_)
    X = at.get_array("material")
    theta, rho = X[:, 0] / R, R - X[:, 1]
    rng = np.random.default_rng(seed)
    at.positions = np.column_stack([rho * np.cos(theta), rho * np.sin(theta),
                                    X[:, 2] + pitch * theta / (2 * np.pi)])
    at.positions += 0.01 * rng.standard_normal(at.positions.shape)
    return at


@pytest.mark.parametrize("with_contact", [True, False])
def test_spiral_through_itself_relaxes_apart_only_with_contact(with_contact):
    at = _spiral(True if with_contact else None)
    assert contact.overlaps(at) > 100
    r = aseleaf.relax(at, fmax=1e-3, steps=3000, optimizer="FIRE", progress=False)
    assert r.converged
    if with_contact:
        assert contact.overlaps(at) == 0
        assert np.ptp(at.positions[:, 2]) > 2.5  # the turns lifted apart
    else:
        assert contact.overlaps(at) > 100  # at rest as it lies: Eq. energy2 lets it be


BAD = [
    ({"radius": -1.0}, r"contact.radius = -1.0 must be a finite number > 0 \(default 1 a\)"),
    ({"radius": 0}, "contact.radius = 0 must be"),
    ({"radius": float("nan")}, "contact.radius = nan must be"),
    ({"radius": "big"}, "contact.radius = 'big' must be"),
    ({"stiffness": 0.0}, r"contact.stiffness = 0.0 must be a finite number > 0 \(default 1 𝒦\)"),
    ({"skin": -0.1}, "contact.skin = -0.1 must be a finite number ≥ 0"),
    ({"exclusion": True}, "contact.exclusion = True must be"),
    ({"radius": 5.0}, "contact.radius = 5 must be below contact.exclusion = 4"),
    ({"radiu": 1.0}, "unknown key contact.radiu; valid keys are radius, stiffness, exclusion"),
    ("on", "contact = 'on' must be true, false or a table"),
]


@pytest.mark.parametrize("bad, match", BAD)
def test_bad_contact_parameters_are_clear_errors(bad, match):
    with pytest.raises(InputError, match=match):
        aseleaf.strip(10, 4, "1", contact=bad)
    with pytest.raises(InputError, match=match):
        LeafCalculator(sheet={"nx": 10, "ny": 4}, metric={"kind": "expression",
                                                         "sqrt_gxx": "1"}, contact=bad)


CONFIG = """
[sheet]
nx = 16
ny = 4
period = 15.0
[metric]
sqrt_gxx = "1 - y/30"
[relax]
fmax = 1e-3
steps = 50
initial = "flat"
noise = 0.01
"""


@pytest.mark.parametrize("section, match", [
    ("[contact]\nradius = -1.0\n", r"contact.radius = -1.0 must be a finite number > 0"),
    ("[contact]\nradius = 4.5\n", "contact.radius = 4.5 must be below contact.exclusion = 4"),
    ("[contact]\nstifness = 2.0\n", "unknown key contact.stifness"),
    ("[contact]\nskin = 'wide'\n", "contact.skin = 'wide' must be"),
    ("contact = 3\n", r"\[contact\] must be a table"),
])
def test_cli_relax_bad_contact_config_exits_2(tmp_path, capsys, section, match):
    import re

    cfg = tmp_path / "run.toml"
    cfg.write_text(section + CONFIG if not section.startswith("[") else CONFIG + section)
    assert main(["relax", str(cfg), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and re.search(match, err), err
    assert not (tmp_path / "out").exists()


def test_config_contact_section_reaches_the_calculator_and_info(tmp_path, capsys):
    from aseleaf.config import load_config

    cfg_path = tmp_path / "run.toml"
    cfg_path.write_text(CONFIG + "[contact]\nstiffness = 2.0\n")
    cfg = load_config(cfg_path)
    assert cfg.contact == {**contact.resolve(True), "stiffness": 2.0}
    assert cfg.build().calc.parameters["contact"] == cfg.contact
    out = tmp_path / "out"
    main(["relax", str(cfg_path), "--out", str(out), "--quiet"])
    capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["config"]["contact"] == cfg.contact and summary["overlaps"] == 0
    assert main(["info", str(out / "leaf.traj"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["contact"] == cfg.contact
    assert info["overlaps"] == 0 and info["self_intersections"] == 0
    empty = tmp_path / "empty.toml"
    empty.write_text(CONFIG + "[contact]\n")
    assert load_config(empty).contact == contact.resolve(True)
    assert load_config(tmp_path / "run.toml").todict()["contact"] == cfg.contact


@pytest.mark.parametrize("contact_", [True, {"radius": 0.9, "stiffness": 3.0}, None])
def test_load_restores_the_contact_term(tmp_path, contact_):
    at = _crumpled("periodic", contact_=contact_)
    e = at.get_potential_energy()
    write(tmp_path / "x.traj", at)
    back = aseleaf.load(tmp_path / "x.traj")
    assert back.calc.todict() == at.calc.todict()
    assert back.get_potential_energy() == pytest.approx(e, rel=1e-12)


def test_cylinder_and_set_take_contact():
    cyl = aseleaf.cylinder(20, 4, "1", contact={"radius": 0.8})
    assert cyl.calc.parameters["contact"]["radius"] == 0.8
    at = _crumpled("periodic")
    e_on = at.get_potential_energy()
    at.calc.set(contact=None)
    e_off = at.get_potential_energy()
    at.calc.set(contact=BUSY)
    assert at.get_potential_energy() == e_on and e_off < e_on


def test_overlaps_counts_atoms_near_material_far_away():
    at = aseleaf.strip(30, 4, "1")
    assert contact.overlaps(at) == 0
    top = at.get_array("material")[:, 0] >= 15
    at.positions[top, 0] -= 15.0
    at.positions[top, 2] += 0.3  # the upper half 0.3 a above the lower: every atom overlaps
    assert contact.overlaps(at) == len(at)
    assert contact.overlaps(at, distance=0.2) == 0
    assert contact.overlaps(at, material_distance=20.0) == 0  # 15 a apart at rest
    with pytest.raises(InputError, match="distance must be a positive number"):
        contact.overlaps(at, distance=-1)
    with pytest.raises(InputError, match="needs an aseleaf sheet"):
        contact.overlaps(at.copy())


def test_mesh_self_intersections_flat_and_folded():
    for flat in (aseleaf.strip(20, 6, "1", noise=0.05), aseleaf.strip(20, 6, "1", period=18.0),
                 aseleaf.cylinder(30, 5, "1", noise=0.05)):
        assert mesh.self_intersections(flat) == 0
    at = aseleaf.strip(40, 6, "1")
    x, z = at.get_array("material")[:, 0], at.get_array("material")[:, 2]
    back = x > 20.0  # folded back over the first half, through it at x = 10
    at.positions[back, 0] = 40.0 - x[back]
    at.positions[back, 2] = z[back] + 1.5 * np.sin(2 * np.pi * (x[back] - 20.0) / 20.0)
    pairs = mesh.self_intersections(at, return_pairs=True)
    assert len(pairs) > 0 and mesh.self_intersections(at) == len(pairs)
    nx, ny, _, unrolled, cyl = mesh.grid_shape(at)
    d = mesh.rest_distances(at, mesh.faces(nx, ny, unrolled, cyl), pairs)
    assert d.max() > 15.0  # x = 10 a against x = 30 a, folded onto it
    far = mesh.self_intersections(at, material_distance=4.0)
    assert far == (d > 4.0).sum() and 0 < far <= len(pairs)


def test_mesh_self_intersections_across_the_period():
    """A strip whose right end is folded across the periodic seam, through its own image."""
    at = aseleaf.strip(24, 4, "1", period=24.0)
    x = at.get_array("material")[:, 0]
    end = x > 20.0
    at.positions[end, 0] = 20.0 + 0.3 * (x[end] - 20.0)
    at.positions[end, 2] += 1.0 * (x[end] - 20.0)
    assert mesh.self_intersections(at) == 0  # the end rises, touching nothing
    at.positions[end, 2] = np.where(x[end] > 22, -2.0, 1.0) * (x[end] - 20.0)
    at.positions[end, 0] = 20.0 + 2.0 * (x[end] - 20.0)  # through the image of column 0
    assert mesh.self_intersections(at) > 0


def test_paper_contact_and_start_options(tmp_path, capsys):
    from aseleaf import paper

    with pytest.raises(InputError, match="figure 'edge' takes no contact option; figures with "
                                         "one: Membrane_setup, trumpet"):
        paper.make("edge", tmp_path, contact=True)
    with pytest.raises(InputError, match="takes no start option; figures with one: "
                                         "Membrane_setup"):
        paper.make("trumpet", tmp_path, start="ramp")
    assert main(["paper", "Membrane_setup", "--out", str(tmp_path), "--start", "spiral"]) == 2
    assert "start must be one of 'waves', 'ramp'" in capsys.readouterr().err



def test_membrane_setup_with_contact(tmp_path):
    from aseleaf.figures import membrane_setup as ms

    setup = dataclasses.replace(ms.TINY, contact=contact.resolve(True))
    summary = ms.make(tmp_path, setup=setup)
    assert summary["contact"] == contact.resolve(True)
    assert summary["energy"] == pytest.approx(summary["energy_energy2"]
                                              + summary["energy_contact"])
    assert {"overlaps", "self_intersections", "self_intersections_far"} <= set(summary)
    assert aseleaf.load(tmp_path / "Membrane_setup.traj").calc.parameters["contact"] == \
        contact.resolve(True)


def test_the_contact_subpackage_keeps_the_module_names():
    """aseleaf.contact, split into a subpackage, gives its modules' own objects under the old
    names; the old module's private names resolve, with a DeprecationWarning, for one release."""
    from aseleaf.contact import measures, options, search, term

    assert contact.overlaps is measures.overlaps and contact.far_pairs is search.far_pairs
    assert contact.Contact is term.Contact and contact.resolve is options.resolve
    with pytest.warns(DeprecationWarning, match="aseleaf.contact.term._u"):
        assert contact._u is term._u
    with pytest.warns(DeprecationWarning, match="aseleaf.contact.search.lattice_blocks"):
        assert contact._lattice_blocks is search.lattice_blocks
    with pytest.raises(AttributeError):
        _ = contact._no_such_name
