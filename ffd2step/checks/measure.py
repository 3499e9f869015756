"""Exact area and volume of the deformed mesh, from the lattice directly (no B-rep).

Inside one knot box the lattice R is a polynomial of degree K = Σ k, so on a flat
triangle ``x(s, t) = A + s (B - A) + t (C - A)`` the volume integrand of the
divergence theorem, ``R · (R_s × R_t) / 3``, is a polynomial of degree 3K - 2 in
(s, t): a collapsed (Duffy) Gauss-Legendre rule of ``n >= (3K - 2 + 2) / 2`` points
per direction integrates it exactly. The area integrand ``|R_s × R_t|`` is smooth
inside a box, and the same rule with a few more points gets it to rounding.

The pieces are the mesh's triangles clipped to each knot box they reach, one
triangle and one box at a time (Sutherland-Hodgman): a route of its own, sharing
nothing with the pipeline's cutting (``cutting.py``: knot planes through the whole
mesh, its snapping and welding), so that a piece that cutting loses or doubles
shows as a difference between this measure and the file's.

Far from the origin the integrand about the origin, ``R · n`` with R as large as
the distance, would cancel the digits of the coordinates: the pieces are clipped in
the lattice's local coordinates about its box's centre (:meth:`.Lattice.centred`)
and the divergence theorem is taken about its centre, ``(R - c) · (R_s × R_t) / 3``,
which over a closed surface is the same volume (docs/design.md, "Placement"). For
an open mesh the volume depends on that point and means nothing.

Why not Open CASCADE: it measures the B-rep, which this must check; and its default
integration (``BRepGProp.VolumeProperties``, which FreeCAD's ``Volume`` and CadQuery's
and build123d's ``volume`` use) splits at no knot, so it is exact only on faces and
edges built to be polynomial pieces for it (``docs/design.md``, "Open CASCADE facts");
the adaptive variant is exact on any face but some 20 ms per face.

Owns: the exact area and volume from the lattice (shares no code with cutting). Layer
``checks``: may import base, ``geometry``, ``io``, ``mesh``, ``core``, ``cad``, ``occ_impl`` and
``checks``.
"""

from __future__ import annotations

import numpy as np

from ..core.local import clamp_to_box
from ..geometry import polygons as pg
from ..geometry.lattice import Lattice
from ..mesh.polygon_mesh import PolygonMesh

#: Points evaluated per chunk.
_CHUNK = 200_000
#: Corners a triangle clipped to a box can have: 3, and one more per side of the box.
_MAX_CORNERS = 3 + 6


def triangle_rule(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Collapsed Gauss-Legendre rule on the unit triangle {s, t >= 0, s + t <= 1}:
    exact for polynomials of total degree <= 2n - 2. Returns (st (n*n, 2), weights (n*n,))."""
    x, w = np.polynomial.legendre.leggauss(n)
    x, w = 0.5 * (x + 1.0), 0.5 * w
    a, b = np.meshgrid(x, x, indexing="ij")
    wa, wb = np.meshgrid(w, w, indexing="ij")
    s = a.ravel()
    t = (b * (1.0 - a)).ravel()
    return np.stack([s, t], axis=1), (wa * wb * (1.0 - a)).ravel()


def clip(corners: np.ndarray, counts: np.ndarray, axis: int, value: np.ndarray, above: bool) -> np.ndarray:
    """Clip convex polygons to a half-space ``x[axis] >= value`` (``above``) or
    ``x[axis] <= value`` (Sutherland-Hodgman, one side). Corners on the plane are
    kept as they are; a crossing edge gets its point on the plane, with
    ``x[axis] = value`` exactly.

    corners : (n, m, 3) float, each polygon's first ``counts`` corners in order
    counts : (n,) int, changed in place to the clipped polygons' counts
    value : (n,) float, the plane of each polygon
    Returns (n, m, 3) float, the clipped polygons' corners (at most one more each).
    """
    n, m = corners.shape[:2]
    slot = np.arange(m)
    valid = slot < counts[:, None]
    following = np.where(slot + 1 < counts[:, None], slot + 1, 0)
    ahead = np.take_along_axis(corners, following[..., None], axis=1)
    sign = 1.0 if above else -1.0
    d = sign * (corners[..., axis] - value[:, None])
    d_ahead = sign * (ahead[..., axis] - value[:, None])
    keep = valid & (d >= 0)
    crosses = valid & (((d > 0) & (d_ahead < 0)) | ((d < 0) & (d_ahead > 0)))
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(crosses, d / (d - d_ahead), 0.0)
    cut_point = corners + t[..., None] * (ahead - corners)
    cut_point[..., axis] = value[:, None]
    out = np.stack([corners, cut_point], axis=2).reshape(n, 2 * m, 3)  # each corner, then its edge's cut
    emitted = np.stack([keep, crosses], axis=2).reshape(n, 2 * m)
    order = np.argsort(~emitted, axis=1, kind="stable")[:, : min(2 * m, _MAX_CORNERS)]
    counts[:] = emitted.sum(axis=1)
    return np.take_along_axis(out, order[..., None], axis=1)


def _intervals(breaks: np.ndarray, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first and last interval between ``breaks`` (m + 1,) that ``[low, high]``
    reaches with positive length (both (n,) int). A range on a breakpoint gets the
    interval above it (below it at the last), so a piece lying in a knot plane counts once."""
    last = len(breaks) - 2
    first = np.clip(np.searchsorted(breaks, low, side="right") - 1, 0, last)
    final = np.clip(np.searchsorted(breaks, high, side="left") - 1, 0, last)
    return first, np.maximum(first, final)


def triangles_in_boxes(corners: np.ndarray, lattice: Lattice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every triangle clipped to each knot box it reaches, then fanned.

    corners : (t, 3, 3) float, triangles in the lattice's local coordinates, inside its box
    Returns (pieces (q, 3, 3) float triangles, spans (q, 3) int: the knot span of
    each piece's box per axis, source (q,) int: its triangle).
    """
    breaks = [lattice.breakpoints(a) for a in range(3)]
    span_of = [lattice.span_of_interval(a) for a in range(3)]
    first, size = [], []
    for a in range(3):
        lo, hi = _intervals(breaks[a], corners[..., a].min(axis=1), corners[..., a].max(axis=1))
        first.append(lo)
        size.append(hi - lo + 1)
    boxes = size[0] * size[1] * size[2]
    source = np.repeat(np.arange(len(corners)), boxes)
    rank = pg.rank_in_runs(boxes)
    box = np.stack(
        [
            first[0][source] + rank % size[0][source],
            first[1][source] + rank // size[0][source] % size[1][source],
            first[2][source] + rank // (size[0][source] * size[1][source]),
        ],
        axis=1,
    )
    poly = np.zeros((len(source), _MAX_CORNERS, 3))
    poly[:, :3] = corners[source]
    counts = np.full(len(source), 3, dtype=np.int64)
    for a in range(3):
        for above, end in ((True, 0), (False, 1)):
            poly = clip(poly, counts, a, breaks[a][box[:, a] + end], above)
    fans = np.maximum(counts - 2, 0)
    piece = np.repeat(np.arange(len(source)), fans)
    k = pg.rank_in_runs(fans)
    pieces = np.stack([poly[piece, 0], poly[piece, k + 1], poly[piece, k + 2]], axis=1)
    spans = np.stack([span_of[a][box[piece, a]] for a in range(3)], axis=1)
    return pieces, spans, source[piece]


def area_volume(mesh: PolygonMesh, lattice: Lattice, extra_points: int = 4) -> tuple[float, float]:
    """Exact (area, volume) of the image of a cleaned mesh under the lattice.

    The volume is meaningful for closed meshes (outward normals give it positive).
    ``extra_points`` per direction beyond what the volume needs refine the area.
    """
    lattice = lattice.centred()  # the same volume, local coordinates about its box's centre
    vertices = clamp_to_box(mesh, lattice)
    k = int(sum(lattice.degree))
    st, w = triangle_rule((3 * k - 2 + 2 + 1) // 2 + extra_points)
    area = volume = 0.0
    triangles = vertices[mesh.triangles()]
    per_triangles = max(1, _CHUNK // (len(w) * 8))  # pieces: a few per triangle
    for lo in range(0, len(triangles), per_triangles):
        pieces, spans, _ = triangles_in_boxes(triangles[lo : lo + per_triangles], lattice)
        a = pieces[:, 0]
        e1 = pieces[:, 1] - a
        e2 = pieces[:, 2] - a
        pts = (a[:, None, :] + st[None, :, :1] * e1[:, None, :] + st[None, :, 1:] * e2[:, None, :]).reshape(-1, 3)
        at = np.repeat(spans, len(w), axis=0)
        r = lattice.evaluate(pts, at, relative=True)  # R minus the lattice's centre
        jac = lattice.jacobian(pts, at)
        rs = np.einsum("nij,nj->ni", jac, np.repeat(e1, len(w), axis=0))
        rt = np.einsum("nij,nj->ni", jac, np.repeat(e2, len(w), axis=0))
        cr = np.cross(rs, rt)
        ww = np.tile(w, len(pieces))
        volume += float(np.dot(ww, np.einsum("ni,ni->n", r, cr))) / 3.0
        area += float(np.dot(ww, np.linalg.norm(cr, axis=1)))
    return area, volume


def triangles_volume(corners: np.ndarray, lattice: Lattice, centre: np.ndarray | None = None) -> float:
    """The divergence theorem's volume integral over the images of triangles, each in
    its own winding: ``sum of the integral of (R - centre) . (R_s x R_t) / 3``.

    corners : (t, 3, 3) float, triangles in the lattice's local coordinates, inside its box
    centre : (3,) float, a world point (default: the control points' mean); for a
        closed, consistently wound set of triangles the result is the volume its image
        encloses whatever the centre, and measuring about a point near the part keeps
        the rounding at the part's size, not its distance from the origin.
    Each triangle is clipped to the knot boxes as :func:`area_volume` does, and the
    rule is exact for the integrand's degree 3K - 2.
    """
    centre = lattice.control_points.reshape(-1, 3).mean(axis=0) if centre is None else np.asarray(centre, float)
    st, w = triangle_rule((3 * int(sum(lattice.degree)) - 2 + 2 + 1) // 2)
    volume = 0.0
    per_triangles = max(1, _CHUNK // (len(w) * 8))
    for lo in range(0, len(corners), per_triangles):
        pieces, spans, _ = triangles_in_boxes(corners[lo : lo + per_triangles], lattice)
        by_box = np.lexsort(spans.T[::-1])  # points grouped by knot box: the lattice need not sort them
        pieces, spans = pieces[by_box], spans[by_box]
        a = pieces[:, 0]
        e1 = pieces[:, 1] - a
        e2 = pieces[:, 2] - a
        pts = (a[:, None, :] + st[None, :, :1] * e1[:, None, :] + st[None, :, 1:] * e2[:, None, :]).reshape(-1, 3)
        at = np.repeat(spans, len(w), axis=0)
        r = lattice.evaluate(pts, at) - centre
        jac = lattice.jacobian(pts, at)
        cr = np.cross(
            np.einsum("nij,nj->ni", jac, np.repeat(e1, len(w), axis=0)),
            np.einsum("nij,nj->ni", jac, np.repeat(e2, len(w), axis=0)),
        )
        volume += float(np.dot(np.tile(w, len(pieces)), np.einsum("ni,ni->n", r, cr))) / 3.0
    return volume
