"""A picture of a lattice before a long conversion: the mesh and the lattice's
control net, before (the identity lattice of the same knots and frame) and after,
side by side in one PNG (``ffd2step lattice MESH -o L.json --preview L.png``).

The "after" panel moves the mesh's vertices only (traditional FFD): enough to see
the box and what moves; the STEP file ffd2step writes is the exact image. So that
the moved vertices follow the lattice, a mesh of few triangles is drawn midpoint-
subdivided; a mesh of more than :data:`MAX_FACES` triangles is drawn simplified
(vertex clustering on a grid), so that drawing takes about a second whatever its
size. Control points away from their identity place (farther than
``BOX_FACE_IDENTITY_REL`` of the box diagonal) are drawn in another colour.

matplotlib is an optional dependency (``pip install "ffd2step[preview]"``),
imported only when a preview is drawn; drawing never opens a window (Agg).

Owns: :func:`write_preview`. Layer ``app``: may import every layer but ``cli``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import tolerances as tol
from ..core.baselines import subdivide
from ..core.local import box_diagonal, identity_net, moved_control_points
from ..errors import InputError
from ..geometry.lattice import Lattice
from ..io.atomic import atomic_write, check_writable
from ..mesh.clean import load
from ..mesh.polygon_mesh import PolygonMesh
from .control_net import control_net_segments

#: The picture: inches and dots per inch, so (FIGSIZE * DPI) pixels, 1200 x 600.
FIGSIZE = (12.0, 6.0)
DPI = 100
#: The share of the picture's height, from the bottom, that the two panels fill (the
#: left half and the right half); the band above holds the titles and the legend.
PANEL_HEIGHT = 0.86
#: A mesh with more triangles than this is drawn simplified to at most this many.
MAX_FACES = 30000
#: A mesh of few triangles is drawn subdivided (midpoints), up to this many times and
#: to at most this many triangles, so that its moved vertices show the lattice's curve.
MAX_SUBDIVISIONS = 4
SUBDIVIDED_FACES = 6000
#: Grid cells along the mesh's longest side tried, finest first, when simplifying.
CLUSTER_GRIDS = (256, 192, 128, 96, 64, 48, 32, 24, 16, 12, 8)
#: The view of both panels (degrees), as in ``scripts/figures.py``.
ELEV, AZIM = 24.0, -58.0

MESH_COLOUR = (0.62, 0.64, 0.68)
MESH_ALPHA = 0.55
NET_COLOUR = "#1f4e99"
MOVED_COLOUR = "#d62728"
LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])

INSTALL_HINT = 'drawing a preview needs matplotlib, which is not installed: pip install "ffd2step[preview]"'


def _matplotlib():
    """(Figure, FigureCanvasAgg, Line3DCollection, Poly3DCollection, Line2D), or the
    one-line :class:`InputError` saying how to install matplotlib."""
    try:
        import mpl_toolkits.mplot3d  # noqa: F401  (registers the "3d" projection)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection
    except ImportError:
        raise InputError(INSTALL_HINT) from None
    return Figure, FigureCanvasAgg, Line3DCollection, Poly3DCollection, Line2D


def check_available() -> None:
    """Raise the one-line :class:`InputError` of a missing matplotlib now, before any
    other work (the command line calls it before it writes anything)."""
    _matplotlib()


@dataclass(frozen=True, kw_only=True)
class DrawnMesh:
    """The triangles a preview draws for a mesh.

    vertices : (m, 3) float, world coordinates
    triangles : (t, 3) int into ``vertices``
    total : how many (fan) triangles the mesh has
    note : how the drawn triangles relate to the mesh's ("" when they are its own)
    """

    vertices: np.ndarray
    triangles: np.ndarray
    total: int
    note: str


def drawn_mesh(mesh: PolygonMesh, max_faces: int = MAX_FACES) -> DrawnMesh:
    """The mesh's fan triangles as the preview draws them: subdivided if few
    (:data:`SUBDIVIDED_FACES`), simplified if more than ``max_faces``
    (:func:`cluster`), else as they are. Deterministic; numpy throughout."""
    tri = mesh.triangles()
    total = len(tri)
    used, inverse = np.unique(tri, return_inverse=True)
    vertices, tri = mesh.vertices[used], inverse.reshape(-1, 3)
    if total > max_faces:
        vertices, tri = cluster(vertices, tri, max_faces)
        return DrawnMesh(
            vertices=vertices, triangles=tri, total=total, note=f"drawn simplified to {len(tri):,} triangles"
        )
    levels = 0
    while levels < MAX_SUBDIVISIONS and total * 4 ** (levels + 1) <= SUBDIVIDED_FACES:
        levels += 1
    if levels:
        vertices, tri = subdivide(vertices, tri, levels)
        return DrawnMesh(
            vertices=vertices, triangles=tri, total=total, note=f"drawn subdivided {levels}x, {len(tri):,} triangles"
        )
    return DrawnMesh(vertices=vertices, triangles=tri, total=total, note="")


def cluster(vertices: np.ndarray, triangles: np.ndarray, max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering: the vertices in each cell of a grid become one (their
    mean), triangles that collapse or repeat are dropped. The finest grid of
    :data:`CLUSTER_GRIDS` that leaves at most ``max_faces`` triangles is used (an
    even subsample of what the coarsest leaves, should that still be too many).

    vertices : (n, 3) float; triangles : (t, 3) int -> ((m, 3) float, (t', 3) int)
    """
    lo = vertices.min(axis=0)
    size = max(float(np.max(vertices.max(axis=0) - lo)), np.finfo(float).tiny)
    for cells in CLUSTER_GRIDS:
        idx = np.minimum((vertices - lo) * (cells / size), cells).astype(np.int64)
        key = (idx[:, 0] * (cells + 1) + idx[:, 1]) * (cells + 1) + idx[:, 2]
        cell, of_vertex = np.unique(key, return_inverse=True)
        count = np.bincount(of_vertex, minlength=len(cell))
        centre = np.stack([np.bincount(of_vertex, vertices[:, a], len(cell)) for a in range(3)], axis=1)
        t = of_vertex[triangles]
        t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 2] != t[:, 0])]
        _, first = np.unique(np.sort(t, axis=1), axis=0, return_index=True)
        t = t[np.sort(first)]
        if len(t) <= max_faces:
            break
    if len(t) > max_faces:
        t = t[np.linspace(0, len(t) - 1, max_faces).astype(np.int64)]
    return centre / count[:, None], t


def write_preview(
    mesh: PolygonMesh | str | os.PathLike | None,
    lattice: Lattice,
    path: str | os.PathLike,
    *,
    max_faces: int = MAX_FACES,
) -> Path:
    """Draw the mesh and the lattice's control net, before and after, into a PNG.

    mesh : :class:`PolygonMesh`, anything :func:`.clean.load` takes, or None (the
        control net alone)
    lattice : the deformed lattice; "before" is the identity lattice of its knots
        and frame, "after" moves the mesh's vertices with :meth:`Lattice.deform`
    path : the PNG to write, whole or not at all (a temporary file beside it, then a
        rename, which replaces a file already there)
    max_faces : at most this many triangles of the mesh are drawn (:func:`drawn_mesh`)

    The picture is ``FIGSIZE * DPI`` pixels (1200 x 600): two 3-D panels, the left
    and the right half below the title band (:data:`PANEL_HEIGHT`), with the same
    view, the same limits and equal aspect; the same input gives the same bytes.
    Returns ``path``. Raises :class:`InputError` if matplotlib is missing or
    ``path`` cannot be written.
    """
    Figure, FigureCanvasAgg, Line3DCollection, Poly3DCollection, Line2D = _matplotlib()
    if max_faces < 1:
        raise InputError(f"max_faces must be at least 1, not {max_faces}")
    path = Path(path)
    check_writable(path)
    if mesh is not None and not isinstance(mesh, PolygonMesh):
        mesh = load(mesh)
    home = identity_net(lattice)
    moved = moved_control_points(lattice)
    # what moves less than the tolerance is drawn where it is: an identity lattice
    # draws its two panels alike, to the pixel
    after = np.where(moved[..., None], lattice.control_points, home)
    nets = [Lattice(lattice.degree, lattice.knots, cp, frame=lattice.frame) for cp in (home, after)]
    drawn, images = _mesh_images(mesh, lattice, max_faces)
    lo, hi = _limits(np.concatenate([home.reshape(-1, 3), after.reshape(-1, 3)] + [t.reshape(-1, 3) for t in images]))

    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    FigureCanvasAgg(fig)
    fig.suptitle(_title(mesh, drawn, lattice, moved), y=0.985, fontsize=11)
    titles = ("before (identity lattice)", "after" if drawn is None else "after (vertices moved; the STEP is exact)")
    flat = moved.ravel()
    for n, (net, tris, title) in enumerate(zip(nets, images, titles)):
        fig.text(0.25 + 0.5 * n, PANEL_HEIGHT + 0.005, title, ha="center", va="bottom", fontsize=10)
        ax = fig.add_axes((0.5 * n, 0.0, 0.5, PANEL_HEIGHT), projection="3d", computed_zorder=False)
        _frame_axes(ax, lo, hi)
        if len(tris):
            ax.add_collection3d(Poly3DCollection(tris, facecolors=_shade(tris), edgecolors="none", zorder=1))
        _draw_net(ax, Line3DCollection, net, home.reshape(-1, 3), flat, paths=n > 0)
    handles = [] if drawn is None else [Line2D([], [], color=MESH_COLOUR, lw=6, label="mesh")]
    handles += [
        Line2D([], [], color=NET_COLOUR, lw=1, marker="o", ms=3, label="control net"),
        Line2D([], [], color=MOVED_COLOUR, lw=0, marker="o", ms=3, label="moved control points"),
    ]
    fig.legend(
        handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.955), ncols=len(handles), frameon=False, fontsize=8
    )
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=DPI, metadata={"Software": None}), ".tmp.png")
    return path


def _mesh_images(mesh: PolygonMesh | None, lattice: Lattice, max_faces: int):
    """(the drawn mesh or None, [before, after]): the drawn triangles (t, 3, 3) before
    and after the lattice moves their vertices; a vertex that moves less than the
    tolerance (``BOX_FACE_IDENTITY_REL`` of the box diagonal) is drawn where it is."""
    if mesh is None:
        return None, [np.empty((0, 3, 3))] * 2
    diag = box_diagonal(lattice)
    drawn = drawn_mesh(mesh, max_faces)
    image = lattice.deform(drawn.vertices)
    still = np.linalg.norm(image - drawn.vertices, axis=1) <= tol.BOX_FACE_IDENTITY_REL * diag
    image[still] = drawn.vertices[still]
    return drawn, [drawn.vertices[drawn.triangles], image[drawn.triangles]]  # (t, 3, 3) each


def _limits(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo (3,), hi (3,)): the panels' limits about points (p, 3), with a margin, no
    side thinner than 1e-3 of the longest."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    extent = np.maximum(hi - lo, 1e-3 * float(np.max(hi - lo)))
    return (lo + hi) / 2 - 0.52 * extent, (lo + hi) / 2 + 0.52 * extent


def _title(mesh: PolygonMesh | None, drawn, lattice: Lattice, moved: np.ndarray) -> str:
    """The picture's title: the lattice, how many control points moved, the mesh."""
    if drawn is None:
        what = "no mesh"
    else:
        what = f"mesh: {mesh.polygon_count:,} polygons"
        what += f" ({drawn.note})" if drawn.note else ""
    return (
        f"lattice degree {'×'.join(map(str, lattice.degree))}, {'×'.join(map(str, lattice.counts))} = "
        f"{moved.size} control points, {int(moved.sum())} moved; {what}"
    )


def _frame_axes(ax, lo: np.ndarray, hi: np.ndarray) -> None:
    """A panel's view, limits (lo, hi (3,)), equal aspect and axis labels."""
    ax.view_init(elev=ELEV, azim=AZIM)
    ax.set_proj_type("ortho")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo), zoom=0.94)
    for label, axis in zip("xyz", (ax.xaxis, ax.yaxis, ax.zaxis)):
        axis.set_label_text(label, fontsize=8)
    ax.tick_params(labelsize=7)


def _draw_net(ax, Line3DCollection, net: Lattice, home: np.ndarray, flat: np.ndarray, paths: bool) -> None:
    """A panel's control net and its points, the moved ones (``flat`` (c,) bool) in
    their colour; with ``paths`` (the "after" panel) dotted lines from their identity
    place (``home`` (c, 3))."""
    ax.add_collection3d(
        Line3DCollection(control_net_segments(net), colors=NET_COLOUR, linewidths=0.8, alpha=0.85, zorder=2)
    )
    cp = net.control_points.reshape(-1, 3)
    if paths and flat.any():  # where the moved control points came from
        lines = np.stack([home[flat], cp[flat]], axis=1)
        ax.add_collection3d(
            Line3DCollection(lines, colors=MOVED_COLOUR, linewidths=0.6, alpha=0.7, linestyles="dotted", zorder=3)
        )
    for mask, colour in ((~flat, NET_COLOUR), (flat, MOVED_COLOUR)):
        if mask.any():
            ax.scatter(*cp[mask].T, s=10, c=colour, depthshade=False, zorder=4, edgecolors="none")


def _shade(tris: np.ndarray) -> np.ndarray:
    """(t, 4) RGBA: a light grey per triangle (t, 3, 3), lit from :data:`LIGHT` on
    either side, half transparent so that the net behind shows."""
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    length = np.linalg.norm(n, axis=1)
    lit = np.abs(n @ LIGHT) / np.where(length > 0, length, 1.0)
    rgb = np.clip(np.asarray(MESH_COLOUR)[None, :] * (0.8 + 0.35 * lit[:, None]), 0.0, 1.0)
    return np.concatenate([rgb, np.full((len(tris), 1), MESH_ALPHA)], axis=1)
