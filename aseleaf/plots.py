"""Pictures of sheets with matplotlib's Agg backend (no display): PNG and PDF.

* :func:`render_sheet` — a lit 3-D view of the mid-surface (Fig. `Membrane_setup`, upper;
  Fig. `trumpet`, in the frame of the cylinder's axis), the one 3-D renderer of every
  figure, built from :func:`sheet_surface`, :func:`shaded_triangles` and :func:`shade`;
* :func:`material_plane` — the sheet in its material coordinates, coloured by height
  or energy (Fig. `Membrane_setup`, lower panel);
* :func:`convergence` — energy and fmax against optimizer step of a trajectory.

Surfaces come from :mod:`aseleaf.mesh` (the lattice's own triangles), so what is
drawn is what :func:`aseleaf.mesh.export` writes.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from ase import Atoms

from . import mesh
from .errors import InputError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["FORMATS", "render_sheet", "sheet_surface", "shaded_triangles", "shade",
           "material_plane", "convergence", "read_convergence", "save", "new_figure"]

FORMATS = (".png", ".pdf")
LABELS = {"height": "height z / a", "energy": r"energy per atom / $\mathcal{K}a^3$",
          "overlaps": "overlapping atom (1) or not (0)"}
CMAPS = {"height": "viridis", "energy": "magma", "overlaps": "coolwarm"}


def new_figure(**kwargs) -> Figure:
    """A figure not registered with pyplot (so nothing needs a display or closing).

    Parameters
    ----------
    **kwargs
        Passed to :class:`matplotlib.figure.Figure` (``figsize``, ``dpi``, ...).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def quick_note(quick: bool, fmax: float, converged: bool, target: float | None = None) -> str:
    """What a figure's title and summary must say of a relaxation that stopped early.

    "quick: fmax …, not converged" for a quick figure, "fmax …, not converged"
    for a full one, "" when it converged. ``target`` is the full figure's
    fmax: a quick run that met only its own looser fmax is not converged.
    """
    if converged and (target is None or fmax <= target):
        return ""
    return ("quick: " if quick else "") + f"fmax {fmax:.1e}, not converged"


def check_suffix(path: str | Path) -> Path:
    """``path`` as a Path, or an :class:`InputError` unless it ends in .png or .pdf."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise InputError(f"cannot save a picture as {str(path)!r}: unknown suffix "
                         f"{path.suffix or '(none)'!r}; valid suffixes are {', '.join(FORMATS)}")
    return path


def save(fig: Figure, path: str | Path, dpi: int = 150) -> Path:
    """Save ``fig`` to ``path`` (.png or .pdf) through a temporary file and a rename.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        A .png or .pdf file; its folder is made if missing.
    dpi : int
        Resolution of a PNG.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InputError
        For another suffix.
    """
    from .io import AtomicPath

    path = check_suffix(path)
    with AtomicPath(path) as tmp:
        fig.savefig(tmp, format=path.suffix[1:].lower(), dpi=dpi, bbox_inches="tight")
    return path


def _values_label(color_by: str | np.ndarray) -> str:
    return LABELS.get(color_by, color_by) if isinstance(color_by, str) else "value"


def _values(atoms: Atoms, color_by) -> tuple[np.ndarray, str]:
    return mesh.atom_values(atoms, color_by), _values_label(color_by)


def _view_vector(elev: float, azim: float) -> np.ndarray:
    """Unit vector from the scene towards the eye of a matplotlib 3-D view."""
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def shade(rgba_f4: np.ndarray, normal_f3: np.ndarray, light_3: np.ndarray, eye_3: np.ndarray,
          ambient: float = 0.4) -> np.ndarray:
    """Two-sided Lambert shading plus a little specular light of face colours.

    Parameters
    ----------
    rgba_f4 : numpy.ndarray
        (F, 4) face colours.
    normal_f3 : numpy.ndarray
        (F, 3) face normals (either orientation).
    light_3, eye_3 : numpy.ndarray
        Unit vectors towards the light and the eye.
    ambient : float
        The unlit share of the colour.

    Returns
    -------
    numpy.ndarray
        (F, 4) shaded colours.
    """
    n_f3 = normal_f3 * np.where(normal_f3 @ eye_3 < 0, -1.0, 1.0)[:, None]
    diffuse_f = np.clip(n_f3 @ light_3, 0.0, 1.0)
    half_3 = light_3 + eye_3
    half_3 = half_3 / np.linalg.norm(half_3)
    spec_f = 0.25 * np.clip(n_f3 @ half_3, 0.0, 1.0) ** 30
    out = rgba_f4.copy()
    out[:, :3] = np.clip(rgba_f4[:, :3] * (ambient + (1 - ambient) * diffuse_f[:, None])
                         + spec_f[:, None], 0.0, 1.0)
    return out


def render_sheet(atoms: Atoms, path_or_ax: str | Path | Axes,
                 color_by: str | np.ndarray = "height", elev: float = 35.0, azim: float = -60.0,
                 vmin: float | None = None, vmax: float | None = None, cmap: str | None = None,
                 light: tuple[float, float] = (-45.0, 60.0), colorbar: bool | Axes = True,
                 title: str | None = None, axes: bool = False, tiles: int = 1,
                 zoom: float = 1.0, figsize=(8.0, 6.0), dpi: int = 150,
                 frame: tuple[np.ndarray, np.ndarray] | None = None,
                 label: str | None = None) -> Path | Axes:
    """A shaded 3-D view of the mid-surface, equal aspect, coloured by ``color_by``.

    ``color_by``: "height" (z; the radius for a cylinder), "energy" (per atom), an
    atoms array name or a per-atom array, on [vmin, vmax] through ``cmap``; ``label``
    names it on the colour bar. ``light`` = (azimuth, elevation) in degrees of the
    light, relative to the view, so ripples are lit the same way from any (elev,
    azim). ``tiles`` > 1 draws that many periods of an x-periodic strip side by
    side. ``frame`` = (origin_3, basis_33) draws the sheet in another frame,
    (p_3 − origin_3) @ basis_33 (e.g. a cylinder's axis frame,
    :meth:`aseleaf.flower.rim.Rim.basis_33`). With a path (.png or .pdf) a figure is made
    and saved and the path returned; with a 3-D Axes the sheet is drawn into it and
    the Axes returned. ``zoom`` scales the box in its Axes (matplotlib's default
    leaves a wide margin). ``colorbar`` may be an Axes to draw the colour bar into.

    Parameters
    ----------
    atoms : ase.Atoms
        A sheet with its LeafCalculator (strip or cylinder).
    path_or_ax : str, Path or mpl_toolkits.mplot3d.axes3d.Axes3D
        Where to draw, as above.
    color_by : str or numpy.ndarray
        What colours the faces.
    elev, azim : float
        The view, degrees.
    vmin, vmax : float, optional
        The colour range; default the data's.
    cmap : str, optional
        A matplotlib colour map.
    light : tuple of float
        (azimuth, elevation) of the light relative to the view, degrees.
    colorbar : bool or matplotlib.axes.Axes
        Draw a colour bar (into this Axes).
    title : str, optional
        The title.
    axes : bool
        Draw the 3-D axes.
    tiles : int
        Periods of an x-periodic strip side by side.
    zoom : float
        Scale of the box in its Axes.
    figsize : tuple of float
        Inches, with a path.
    dpi : int
        Resolution of a PNG.
    frame : tuple of numpy.ndarray, optional
        (origin_3, basis_33) of another frame.
    label : str, optional
        The colour bar's label.

    Returns
    -------
    Path or Axes
        The file written, or the Axes drawn into.

    Raises
    ------
    InputError
        For an unknown ``color_by``, a bad suffix, or ``tiles`` > 1 on a sheet
        that is not an x-periodic strip.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    path, fig, ax = _axes_3d(path_or_ax, figsize)
    verts_v3, faces_f3, value_f = sheet_surface(atoms, color_by, tiles, frame)
    lo, hi = mesh.color_range(value_f, vmin, vmax)
    cmap = cmap or CMAPS.get(color_by if isinstance(color_by, str) else "", "viridis")
    tri_f33, rgba_f4 = shaded_triangles(verts_v3, faces_f3, value_f, (lo, hi), cmap,
                                        elev, azim, light)
    poly = Poly3DCollection(tri_f33, facecolors=rgba_f4, edgecolors="none", linewidths=0,
                            antialiased=False, rasterized=True)  # PDFs: one image, not 10⁵ paths
    poly.set_clip_on(False)  # a zoomed, wide sheet may run past the square 3-D viewport
    ax.add_collection3d(poly)
    _fit_view(ax, verts_v3, elev, azim, zoom, axes)
    if title:
        ax.set_title(title)
    if colorbar is not False and colorbar is not None:
        _colorbar(ax, colorbar, (lo, hi), cmap, label or _values_label(color_by))
    return ax if path is None else save(fig, path, dpi=dpi)


def sheet_surface(atoms: Atoms, color_by: str | np.ndarray = "height", tiles: int = 1,
                  frame: tuple[np.ndarray, np.ndarray] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(verts_v3, faces_f3, value_f) of the mid-surface (:mod:`aseleaf.mesh`) as drawn.

    ``tiles`` periods of an x-periodic strip, then mapped into ``frame``
    (see :func:`render_sheet`); ``value_f`` is ``color_by`` averaged over each face.

    Parameters
    ----------
    atoms : ase.Atoms
        The sheet.
    color_by, tiles, frame
        As for :func:`render_sheet`.

    Returns
    -------
    verts_v3 : numpy.ndarray
        (V, 3) vertices.
    faces_f3 : numpy.ndarray
        (F, 3) triangles.
    value_f : numpy.ndarray
        (F,) the colouring value per face.
    """
    value_i = mesh.atom_values(atoms, color_by)
    verts_v3 = mesh.vertices(atoms)
    nx, ny, _, unrolled, cyl = mesh.grid_shape(atoms)
    faces_f3 = mesh.faces(nx, ny, unrolled, cyl)
    value_f = mesh.vertex_values(atoms, value_i)[faces_f3].mean(axis=1)
    if isinstance(tiles, bool) or not isinstance(tiles, int | np.integer) or tiles < 1:
        raise InputError(f"tiles must be a positive integer, got {tiles!r}")
    if tiles > 1:
        if not unrolled:
            raise InputError(f"tiles={tiles} repeats the period of an x-periodic strip; this "
                             "sheet has none")
        nv = len(verts_v3)
        verts_v3 = np.concatenate([verts_v3 + k * np.asarray(atoms.cell[0])
                                   for k in range(tiles)])
        faces_f3 = np.concatenate([faces_f3 + k * nv for k in range(tiles)])
        value_f = np.tile(value_f, tiles)
    if frame is not None:
        verts_v3 = _in_frame(verts_v3, frame)
    return verts_v3, faces_f3, value_f


def _in_frame(verts_v3: np.ndarray, frame: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(p_3 − origin_3) @ basis_33 for every vertex."""
    try:
        origin_3, basis_33 = (np.asarray(f, dtype=float) for f in frame)
    except (TypeError, ValueError):
        origin_3 = basis_33 = np.empty(0)
    if origin_3.shape != (3,) or basis_33.shape != (3, 3) or not np.all(np.isfinite(basis_33)):
        raise InputError(f"frame must be (origin_3, basis_33), a point (3,) and a basis (3, 3) "
                         f"whose columns are the new axes; got {frame!r}")
    return (verts_v3 - origin_3) @ basis_33


def shaded_triangles(verts_v3: np.ndarray, faces_f3: np.ndarray, value_f: np.ndarray,
                     value_range: tuple[float, float], cmap: str, elev: float, azim: float,
                     light: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Each face's corners and its colour, lit by :func:`shade`.

    Parameters
    ----------
    verts_v3, faces_f3, value_f : numpy.ndarray
        The mesh and its values (:func:`sheet_surface`).
    value_range : tuple of float
        (vmin, vmax) of the colour map.
    cmap : str
        A matplotlib colour map.
    elev, azim : float
        The view, degrees.
    light : tuple of float
        (azimuth, elevation) of the light relative to the view.

    Returns
    -------
    tri_f33 : numpy.ndarray
        (F, 3, 3) corners.
    rgba_f4 : numpy.ndarray
        (F, 4) colours.
    """
    import matplotlib

    lo, hi = value_range
    rgba_f4 = matplotlib.colormaps[cmap](np.clip((value_f - lo) / (hi - lo), 0, 1))
    tri_f33 = verts_v3[faces_f3]
    normal_f3 = np.cross(tri_f33[:, 1] - tri_f33[:, 0], tri_f33[:, 2] - tri_f33[:, 0])
    normal_f3 /= np.maximum(np.linalg.norm(normal_f3, axis=1), 1e-300)[:, None]
    eye_3 = _view_vector(elev, azim)
    light_3 = _view_vector(light[1], azim + light[0])
    return tri_f33, shade(rgba_f4, normal_f3, light_3, eye_3)


def _axes_3d(path_or_ax: str | Path | Axes, figsize) -> tuple[Path | None, Figure, Axes]:
    """(path or None, figure, 3-D Axes): a new figure for a path, or the Axes given."""
    if isinstance(path_or_ax, str | Path):
        path = check_suffix(path_or_ax)
        fig = new_figure(figsize=figsize)
        return path, fig, fig.add_subplot(projection="3d")
    if not hasattr(path_or_ax, "get_zlim"):
        raise InputError("render_sheet draws into a 3-D Axes (projection='3d') or a "
                         ".png/.pdf path")
    return None, path_or_ax.figure, path_or_ax


def _fit_view(ax: Axes, verts_v3: np.ndarray, elev: float, azim: float, zoom: float,
              axes: bool) -> None:
    """Limits and box aspect that fit the vertices at equal scale, the view, the axis labels."""
    lo3, hi3 = verts_v3.min(axis=0), verts_v3.max(axis=0)
    span3 = np.maximum(hi3 - lo3, 1e-3 * max(float(np.max(hi3 - lo3)), 1e-12))
    mid3 = 0.5 * (lo3 + hi3)
    ax.set_xlim(mid3[0] - span3[0] / 2, mid3[0] + span3[0] / 2)
    ax.set_ylim(mid3[1] - span3[1] / 2, mid3[1] + span3[1] / 2)
    ax.set_zlim(mid3[2] - span3[2] / 2, mid3[2] + span3[2] / 2)
    ax.set_box_aspect(span3, zoom=zoom)
    ax.view_init(elev=elev, azim=azim)
    if axes:
        ax.set_xlabel("x / a")
        ax.set_ylabel("y / a")
        ax.set_zlabel("z / a")
    else:
        ax.set_axis_off()


def _colorbar(ax: Axes, colorbar: bool | Axes, value_range: tuple[float, float], cmap: str,
              label: str) -> None:
    """A colour bar of ``cmap`` on ``value_range`` beside ``ax``, or in the Axes ``colorbar``."""
    import matplotlib

    sm = matplotlib.cm.ScalarMappable(norm=matplotlib.colors.Normalize(*value_range),
                                      cmap=matplotlib.colormaps[cmap])
    if colorbar is True:
        ax.figure.colorbar(sm, ax=ax, shrink=0.6, pad=0.02, label=label)
    else:
        ax.figure.colorbar(sm, cax=colorbar, label=label)


def material_plane(atoms: Atoms, ax: Axes, color_by: str | np.ndarray = "height",
                   vmin: float | None = None, vmax: float | None = None,
                   cmap: str | None = None, horizontal: str = "x", colorbar: bool = True):
    """The sheet in material coordinates (x, y), coloured per vertex by ``color_by``.

    The lower panel of Fig. `Membrane_setup`. ``horizontal`` says which material
    axis runs across the panel ("x" or "y"; the paper puts y = 0 on the left).

    Parameters
    ----------
    atoms : ase.Atoms
        The sheet.
    ax : matplotlib.axes.Axes
        Where to draw.
    color_by, vmin, vmax, cmap
        As for :func:`render_sheet`.
    horizontal : {"x", "y"}
        The material axis across the panel.
    colorbar : bool
        Draw a colour bar.

    Returns
    -------
    matplotlib.collections.Collection
        The TriMesh (or collection) drawn.
    """
    from matplotlib.tri import Triangulation

    if horizontal not in ("x", "y"):
        raise InputError(f"horizontal must be 'x' or 'y', got {horizontal!r}")
    value_i, label = _values(atoms, color_by)
    X_v3 = mesh.vertices(atoms, material=True)
    nx, ny, _, unrolled, cyl = mesh.grid_shape(atoms)
    faces_f3 = mesh.faces(nx, ny, unrolled, cyl)
    if cyl:  # the seam triangles would span the whole plane: leave them out here
        X_3 = X_v3[faces_f3, 0]
        faces_f3 = faces_f3[np.ptp(X_3, axis=1) < 0.5 * nx]
    value_v = mesh.vertex_values(atoms, value_i)
    lo, hi = mesh.color_range(value_v, vmin, vmax)
    h, v = (X_v3[:, 0], X_v3[:, 1]) if horizontal == "x" else (X_v3[:, 1], X_v3[:, 0])
    tri = Triangulation(h, v, faces_f3 if horizontal == "x" else faces_f3[:, ::-1])
    cmap = cmap or CMAPS.get(color_by if isinstance(color_by, str) else "", "viridis")
    art = ax.tripcolor(tri, value_v, shading="gouraud", cmap=cmap, vmin=lo, vmax=hi,
                       rasterized=True)
    ax.set_aspect("equal")
    ax.set_xlabel(f"material {horizontal} / a")
    ax.set_ylabel(f"material {'y' if horizontal == 'x' else 'x'} / a")
    if colorbar:
        ax.figure.colorbar(art, ax=ax, label=label, shrink=0.9, pad=0.02)
    return art


def read_convergence(traj_path: str | Path, interval: int | None = None
                     ) -> dict[str, Any]:
    """(step, energy, fmax) of a relaxation: every step, or every frame of its trajectory.

    A trajectory written by ``aseleaf relax`` has the run's checkpoint beside
    it (``checkpoint.npz``), whose history holds every step; it is used when
    it covers the trajectory. Otherwise every frame that carries energy and
    forces gives a row; its step is ``atoms.info["step"]`` when the frames
    carry it, else frame index × ``interval`` when given, else the frame index.

    Parameters
    ----------
    traj_path : str or Path
        The trajectory.
    interval : int, optional
        Steps between frames, if the frames do not say.

    Returns
    -------
    dict
        The rows' columns as arrays (step, energy, fmax) and where they came from.
    """
    from . import checkpoint
    from .io import read_frames

    read_frames(traj_path, -1)  # a missing or unreadable file: a clear InputError
    beside = Path(traj_path).with_name("checkpoint.npz")
    frames = _frame_rows(traj_path, interval)
    if beside.is_file():
        rows = np.asarray(checkpoint.load(beside)["history"], dtype=float).reshape(-1, 3)
        if len(rows) > len(frames["step"]) and rows[-1, 0] >= frames["step"][-1]:
            return {"step": rows[:, 0], "energy": rows[:, 1], "fmax": rows[:, 2],
                    "xlabel": "optimizer step", "source": str(beside)}
    return frames


def _frame_rows(traj_path: str | Path, interval: int | None) -> dict[str, Any]:
    from ase.io import read

    from .calculator import fmax

    frames = read(str(traj_path), index=":", format="traj")
    energy, fmax_k, step = [], [], []
    for k, at in enumerate(frames):
        calc = at.calc
        if calc is None or "energy" not in calc.results or "forces" not in calc.results:
            raise InputError(f"{str(traj_path)!r}: frame {k} carries no energy and forces; a "
                             "convergence plot needs the frames an optimizer wrote")
        energy.append(float(calc.results["energy"]))
        fmax_k.append(fmax(calc.results["forces"]))
        step.append(at.info.get("step"))
    if all(s is not None for s in step):
        x, xlabel = np.asarray(step, dtype=float), "optimizer step"
    elif interval is not None:
        x, xlabel = np.arange(len(frames)) * float(interval), f"optimizer step (frame × {interval})"
    else:
        x, xlabel = np.arange(len(frames), dtype=float), "trajectory frame"
    return {"step": x, "energy": np.asarray(energy), "fmax": np.asarray(fmax_k),
            "xlabel": xlabel, "source": str(traj_path)}


def convergence(traj_path: str | Path, out_path: str | Path, interval: int | None = None,
                dpi: int = 150) -> Path:
    """Energy, E − E_final (log) and fmax against optimizer step, saved to ``out_path``.

    ``out_path`` is .png or .pdf; see :func:`read_convergence` for the rows.
    The title names the run (the trajectory's folder and file).

    Parameters
    ----------
    traj_path : str or Path
        A trajectory written by :func:`aseleaf.relax`.
    out_path : str or Path
        The picture.
    interval : int, optional
        Steps between frames, if the trajectory does not say.
    dpi : int
        Resolution of a PNG.

    Returns
    -------
    Path
        ``out_path``.
    """
    out_path = check_suffix(out_path)
    data = read_convergence(traj_path, interval)
    step, energy = data["step"], data["energy"]
    fig = new_figure(figsize=(6.0, 7.0))
    ax_e, ax_d, ax_f = fig.subplots(3, 1, sharex=True)
    marker = ".-" if len(step) < 300 else "-"
    ax_e.plot(step, energy, marker, ms=3)
    ax_e.set_ylabel(r"energy / $\mathcal{K}a^3$")
    path = Path(traj_path)
    ax_e.set_title(f"{path.parent.name}/{path.name}: E = {energy[-1]:.6g}, "
                   f"fmax = {data['fmax'][-1]:.2e} at step {step[-1]:.0f}", fontsize=9)
    above = energy[:-1] - energy[-1]
    keep = above > 0
    ax_d.semilogy(step[:-1][keep], above[keep], marker, ms=3, color="C2")
    ax_d.set_ylabel(r"$E - E_\mathrm{final}$")
    ax_f.semilogy(step, data["fmax"], marker, ms=3, color="C3")
    ax_f.set_ylabel(r"fmax / $\mathcal{K}a^2$")
    ax_f.set_xlabel(data["xlabel"])
    for ax in (ax_e, ax_d, ax_f):
        ax.grid(alpha=0.3)
    return save(fig, out_path, dpi=dpi)


#: axis labels of sweep-plot keys: (label with units, whether the key counts something)
KEY_LABELS: dict[str, tuple[str, bool]] = {
    "energy": (r"energy E / $\mathcal{K}a^3$", False),
    "fmax": (r"largest force fmax / $\mathcal{K}a^2$", False),
    "steps": ("optimizer steps", True), "wall_s": ("wall time / s", False),
    "converged": ("converged (1 yes, 0 no)", True), "natoms": ("atoms", True),
    "ripples": ("ripples around the rim", True), "dominant_mode": ("dominant rim mode m", True),
    "onset_ripples": ("ripples at their onset", True),
    "onset_step": ("optimizer step of the onset", True),
    "amplitude": ("rim amplitude / a", False), "rim_radius": ("rim radius / a", False),
    "height_ptp": ("rim height, peak to peak / a", False),
    "bound": ("Gauss–Bonnet bound |R∞ ∂_y√g_xx| at the rim (Eq. G-B6)", False),
    "bound_mid": ("Gauss–Bonnet bound |R∞ ∂_y√g_xx| mid-sheet (Eq. G-B6)", False),
    "splay": ("rim splay", False), "period": ("period λ / a", False),
    "sheet_nx": ("nx, atoms along x", True), "sheet_ny": ("ny, rows along y", True),
    "sheet_layers": ("layers", True), "sheet_period": ("period λ / a", False),
    "sheet_a": ("lattice spacing a", False), "sheet_K": (r"modulus $\mathcal{K}$", False),
    "relax_seed": ("seed of the start", True), "relax_steps": ("step budget", True),
    "relax_fmax": (r"target fmax / $\mathcal{K}a^2$", False),
    "relax_noise": ("start noise / a", False),
    "metric_R": ("metric R / a", False), "metric_k": ("metric k / a⁻¹", False),
    "metric_sqrt_g0": ("metric √g0", False),
    "metric_s": ("edge stretch s = √g_xx(0)", False), "metric_ell": ("decay length ℓ / a", False),
    "thickness": ("thickness t / a", False), "overlaps": ("overlapping atoms", True),
    "edge_mode": ("waves a period at the edge", True),
    "edge_wavelength": ("wavelength at the edge / a", False),
    "edge_amplitude": ("amplitude at the edge / a", False),
    "n_generations": ("generations of waves", True),
    "lambda_min": (r"lowest Hessian eigenvalue / $\mathcal{K}/a$", False),
    "E_stretching": (r"stretching energy / $\mathcal{K}a^3$", False),
    "E_bending": (r"bending energy / $\mathcal{K}a^3$", False),
    "E_interlayer": (r"interlayer energy / $\mathcal{K}a^3$", False),
}


def axis_label(key: str) -> tuple[str, bool]:
    """(label with units, counts something) of a sweep row's key: ``energy`` is "energy E /
    𝒦a³" (in mathtext); a named stage's key (``shallow_ripples``) is its key's label "at
    stage shallow"; an unknown key is itself, not a count."""
    if key in KEY_LABELS:
        return KEY_LABELS[key]
    stage, _, rest = key.partition("_")
    if rest in KEY_LABELS and stage not in ("sheet", "metric", "relax", "start"):
        label, count = KEY_LABELS[rest]
        return f"{label}, at stage {stage}", count
    return key, False


def sweep(table: list[dict[str, Any]], out_path: str | Path, x: str, y: str,
          by: str | None = None, dpi: int = 150, log: bool = False,
          lowest: str | None = None) -> Path:
    """``y`` against ``x`` from :func:`aseleaf.sweep.db.aggregate`: the mean over the rows of
    each point, bars from their smallest to their largest value (or, ``lowest``, the row of
    lowest ``lowest``), a line per value of ``by``; ``log``: logarithmic axes.
    Axes are named by :func:`axis_label`, with integer ticks for a count or an x of integers.
    """
    out_path = check_suffix(out_path)
    fig = new_figure(figsize=(6.0, 4.2))
    ax = fig.subplots()
    for i, b in enumerate(dict.fromkeys(r["by"] for r in table)):
        sel = [r for r in table if r["by"] == b]
        xs = np.array([float(r["x"]) for r in sel])
        mean = np.array([r["mean"] for r in sel])
        err = np.array([[r["mean"] - r["min"] for r in sel], [r["max"] - r["mean"] for r in sel]])
        ax.errorbar(xs, mean, yerr=err, fmt="o-", ms=4, lw=1, capsize=3, color=f"C{i % 10}",
                    label=None if by is None else f"{by} = {b}")
    n = sum(r["n"] for r in table)
    (xlabel, x_count), (ylabel, y_count) = axis_label(x), axis_label(y)
    x_count = x_count or all(isinstance(r["x"], int) and not isinstance(r["x"], bool)
                             for r in table)
    from matplotlib.ticker import MaxNLocator

    for axis, count in ((ax.xaxis, x_count), (ax.yaxis, y_count)):
        if count:
            axis.set_major_locator(MaxNLocator(integer=True))
    if log:
        ax.set(xscale="log", yscale="log")
    ax.set(xlabel=xlabel, ylabel=ylabel,
           title=(f"{y} against {x}: the row of lowest {lowest} of each point ({n} rows)"
                  if lowest else f"{y} against {x}: mean over {n} rows, bars min–max"))
    if by is not None:
        ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save(fig, out_path, dpi=dpi)
