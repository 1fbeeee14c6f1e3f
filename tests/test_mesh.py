"""aseleaf.mesh: lattice triangulation, counts, winding, watertightness, colours, formats."""

import numpy as np
import pytest
import trimesh

import aseleaf
from aseleaf import mesh
from aseleaf.errors import InputError
from aseleaf.mesh.files import _arrays

NX, NY = 9, 6


def sheets():
    """(name, atoms, expected open vertices, open faces, boundary edges), from nx and ny."""
    free = aseleaf.strip(NX, NY, "1 - y/40", noise=0.05, seed=1)
    periodic = aseleaf.strip(NX, NY, "1 - y/40", period=NX - 0.5, noise=0.05, seed=2)
    cyl = aseleaf.cylinder(NX, NY, "1", noise=0.05, seed=3)
    return [
        ("free", free, NY * NX, 2 * (NY - 1) * (NX - 1), 2 * (NX - 1) + 2 * (NY - 1)),
        ("periodic", periodic, NY * (NX + 1), 2 * (NY - 1) * NX, 2 * NX + 2 * (NY - 1)),
        ("cylinder", cyl, NY * NX, 2 * (NY - 1) * NX, 2 * NX),
    ]


SHEETS = sheets()
IDS = [s[0] for s in SHEETS]


def _crumple(atoms, amp=0.3, seed=0):
    """A smooth, non-flat shape (so winding and degeneracy are tested off the plane)."""
    X = atoms.get_array("material")
    rng = np.random.default_rng(seed)
    out = atoms.copy()
    out.calc = atoms.calc
    k = rng.uniform(0.3, 0.6, 2)
    out.positions = atoms.positions + amp * np.column_stack(
        [np.zeros(len(X)), np.zeros(len(X)), np.sin(k[0] * X[:, 0]) * np.cos(k[1] * X[:, 1])])
    return out


def test_faces_are_the_lattice_triangles():
    """Every face of the flat mid-surface is an equilateral triangle of side a."""
    at = aseleaf.strip(NX, NY, "1", noise=0)
    v = mesh.vertices(at)
    f = mesh.faces(NX, NY)
    sides = np.linalg.norm(v[f] - v[np.roll(f, 1, axis=1)], axis=2)
    np.testing.assert_allclose(sides, 1.0, atol=1e-12)
    # the mid-surface vertex sits halfway between the layers, at material z = 0
    np.testing.assert_allclose(mesh.vertices(at, material=True)[:, 2], 0.0, atol=1e-12)


def test_unrolled_periodic_seam_is_a_lattice_column():
    at = aseleaf.strip(NX, NY, "1", period=float(NX), noise=0)
    v = mesh.vertices(at).reshape(NY, NX + 1, 3)
    np.testing.assert_allclose(v[:, NX], v[:, 0] + [NX, 0, 0], atol=1e-12)
    f = mesh.faces(NX, NY, unrolled=True)
    sides = np.linalg.norm(v.reshape(-1, 3)[f] - v.reshape(-1, 3)[np.roll(f, 1, axis=1)], axis=2)
    np.testing.assert_allclose(sides, 1.0, atol=1e-12)


@pytest.mark.parametrize("name, atoms, nv, nf, ne", SHEETS, ids=IDS)
def test_open_surface_counts_winding_and_normals(name, atoms, nv, nf, ne):
    m = mesh.surface(_crumple(atoms))
    assert (len(m.vertices), len(m.faces)) == (nv, nf)
    assert len(mesh.boundary_edges(m.faces)) == ne
    assert m.is_winding_consistent
    assert not m.is_watertight
    assert m.area_faces.min() > 0.3  # no degenerate faces (an equilateral one has 0.433)
    assert len(m.nondegenerate_faces()) == nf
    if name == "cylinder":  # normals point from layer 0 to layer 1: outward from the axis
        c = m.triangles_center
        radial = c[:, :2] / np.linalg.norm(c[:, :2], axis=1)[:, None]
        assert np.all((m.face_normals[:, :2] * radial).sum(axis=1) > 0.5)
    else:
        assert np.all(m.face_normals[:, 2] > 0.5)


@pytest.mark.parametrize("name, atoms, nv, nf, ne", SHEETS, ids=IDS)
def test_closed_solid_is_watertight_with_outward_normals(name, atoms, nv, nf, ne):
    m = mesh.surface(_crumple(atoms), closed=True)
    assert (len(m.vertices), len(m.faces)) == (2 * nv, 2 * nf + 2 * ne)
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume > 0  # outward normals
    # the volume is the sheet's: area of the mid-surface × the layer spacing √(2/3) a
    open_area = mesh.surface(_crumple(atoms), color_by=None).area
    assert m.volume == pytest.approx(open_area * np.sqrt(2 / 3), rel=0.1)
    assert len(m.nondegenerate_faces()) == len(m.faces)


def test_mirrored_sheet_keeps_outward_normals():
    _, at, *_ = SHEETS[0]
    mirror = at.copy()
    mirror.calc = at.calc
    mirror.positions = mirror.positions * [1, -1, 1]  # a reflection turns the solid inside out
    raw = trimesh.Trimesh(*_arrays(mirror, closed=True)[:2], process=False)
    assert raw.volume < 0
    m = mesh.surface(mirror, closed=True, color_by=None)
    assert m.is_watertight and m.is_winding_consistent and m.volume > 0


def test_colours_follow_energy_and_range():
    _, at, *_ = SHEETS[1]
    at = _crumple(at, amp=0.5)
    e_i = at.get_potential_energies()
    m = mesh.surface(at)
    vc = m.visual.vertex_colors
    assert vc.shape == (len(m.vertices), 4)
    value_v = m.vertex_attributes["value"]
    np.testing.assert_allclose(value_v, mesh.vertex_values(at, e_i))
    # a vertex gets the value of the atoms it is made of: their mean height is its height
    np.testing.assert_allclose(mesh.vertex_values(at, at.positions[:, 2]), m.vertices[:, 2],
                               atol=1e-12)
    assert m.metadata["vmin"] == pytest.approx(value_v.min())
    lo, hi = np.percentile(value_v, [30, 70])
    clipped = mesh.surface(at, vmin=lo, vmax=hi, cmap="magma").visual.vertex_colors
    import matplotlib

    cm = matplotlib.colormaps["magma"]
    low = np.round(np.array(cm(0.0)) * 255).astype(np.uint8)
    np.testing.assert_array_equal(clipped[value_v <= lo], np.broadcast_to(low, (
        int((value_v <= lo).sum()), 4)))
    assert len(np.unique(vc, axis=0)) > 10


def test_colour_by_height_and_array():
    _, at, *_ = SHEETS[0]
    at = _crumple(at)
    m = mesh.surface(at, color_by="height")
    np.testing.assert_allclose(m.vertex_attributes["value"], m.vertices[:, 2])
    arr = np.arange(len(at), dtype=float)
    m2 = mesh.surface(at, color_by=arr, closed=True)
    assert m2.vertex_attributes["value"][0] == 0.0
    with pytest.raises(InputError, match="one value per atom"):
        mesh.surface(at, color_by=arr[:-1])
    with pytest.raises(InputError, match="'curvature' is not known.*energy, height"):
        mesh.surface(at, color_by="curvature")
    with pytest.raises(InputError, match="vmin"):
        mesh.surface(at, vmin=2.0, vmax=1.0)
    with pytest.raises(InputError, match="colormap 'nope'"):
        mesh.surface(at, cmap="nope")


@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("suffix", [".glb", ".ply", ".stl", ".obj"])
def test_each_format_round_trips(tmp_path, suffix, closed):
    _, at, nv, nf, ne = SHEETS[1]
    at = _crumple(at)
    path = mesh.export(at, tmp_path / f"leaf{suffix}", closed=closed)
    assert path.is_file() and path.stat().st_size > 0
    back = trimesh.load(path, force="mesh")   # STL stores triangles only: merge on load
    ref = mesh.surface(at, closed=closed)
    assert (len(back.vertices), len(back.faces)) == ((2 * nv, 2 * nf + 2 * ne) if closed
                                                      else (nv, nf))
    assert back.is_winding_consistent and back.is_watertight == closed
    if suffix == ".glb":  # glTF is y-up: height along +y
        ref.apply_transform(mesh.Z_UP_TO_Y_UP)
    np.testing.assert_allclose(np.sort(back.vertices, axis=0), np.sort(ref.vertices, axis=0),
                               atol=1e-5)
    if closed:  # outward normals survive the rotation and the round trip
        assert back.volume == pytest.approx(ref.volume, rel=1e-6) and back.volume > 0
    assert back.area == pytest.approx(ref.area, rel=1e-6)
    if suffix != ".stl":  # STL has no colours
        assert back.visual.kind == "vertex"
        assert len(np.unique(back.visual.vertex_colors, axis=0)) > 10
    assert not list(tmp_path.glob(".*part"))  # no temporary left behind


def test_export_from_a_trajectory(tmp_path):
    at = aseleaf.strip(12, 4, "1 - y/20", period=11.0, noise=0.02)
    r = aseleaf.relax(at, fmax=1e-2, steps=30, trajectory=tmp_path / "leaf.traj",
                      progress=False)
    assert r.steps > 0
    out = mesh.export(tmp_path / "leaf.traj", tmp_path / "leaf.glb")
    back = trimesh.load(out, force="mesh")
    assert len(back.vertices) == 4 * 13
    x, y, z = mesh.vertices(at).T
    np.testing.assert_allclose(np.sort(back.vertices, axis=0),
                               np.sort(np.column_stack([x, z, -y]), axis=0), atol=1e-5)


def test_bad_suffix_is_refused_before_writing(tmp_path):
    _, at, *_ = SHEETS[0]
    with pytest.raises(InputError, match=r"'\.xyz'.*\.glb, \.ply, \.stl, \.obj"):
        mesh.export(at, tmp_path / "leaf.xyz")
    with pytest.raises(InputError, match="none"):
        mesh.export(at, tmp_path / "leaf")
    assert list(tmp_path.iterdir()) == []


def test_not_a_sheet_is_refused():
    from ase import Atoms

    with pytest.raises(InputError, match="aseleaf sheet"):
        mesh.surface(Atoms("C4", positions=np.eye(4, 3)))


@pytest.mark.parametrize("m, amplitude", [(1, 0.5), (3, 2.0), (7, 0.25)])
def test_height_modes_of_a_pure_wave(m, amplitude):
    at = aseleaf.strip(40, 6, "1", period=40.0)
    x = at.positions[:, 0]
    at.positions[:, 2] += amplitude * np.cos(2 * np.pi * m * x / 40.0)
    y_j, amp_jm = mesh.height_modes(at)
    assert len(y_j) == 6 and np.all(np.diff(y_j) > 0)
    np.testing.assert_allclose(amp_jm[:, m], amplitude, rtol=1e-9)
    others = np.delete(amp_jm, m, axis=1)
    assert others.max() < 1e-9 * amplitude


def test_the_mesh_subpackage_keeps_the_module_names():
    """aseleaf.mesh, split into a subpackage, gives its modules' own objects under the old
    names; the old module's private names resolve, with a DeprecationWarning, for one release."""
    from aseleaf.mesh import files, grid, intersections, triangles

    assert mesh.export is files.export and mesh.surface is files.surface
    assert mesh.faces is grid.faces and mesh.self_intersections is intersections.self_intersections
    with pytest.warns(DeprecationWarning, match="aseleaf.mesh.files._arrays"):
        assert mesh._arrays is files._arrays
    with pytest.warns(DeprecationWarning, match="aseleaf.mesh.triangles.tri_tri"):
        assert mesh._tri_tri is triangles.tri_tri
    with pytest.raises(AttributeError):
        _ = mesh._no_such_name
