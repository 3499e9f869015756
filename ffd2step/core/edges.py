"""Stage 7: one exact curve per boundary segment, shared by the two faces on it.

The image of a straight segment inside one knot box is a Bézier curve of degree
``Σ k_m`` over the axes it moves along (paper Sect. 3.4.2); where it crosses knot
planes that cut neither face on it (region mode) it is a B-spline curve with a
knot at each crossing (:mod:`.spline_images`). Both ends are the vertices' images, so
neighbouring curves meet bit for bit.

Owns: :class:`Edges`, :func:`point_images`, :func:`make_edges` (stage 7). Layer
``core``: may import base, ``geometry``, ``io``, ``mesh`` and the core stages that run
before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol
from ..geometry import polygons as pg
from ..geometry import spline_images as bspline
from ..geometry.bezier_images import PoleSets
from ..geometry.lattice import Lattice
from ..geometry.spline_images import Knots
from .cutting import CutMesh, vertex_levels
from .faces import Faces
from .surfaces import Surfaces


@dataclass(frozen=True, kw_only=True)
class Edges:
    """``e`` edge curves over t in [0, 1], and which one each loop corner runs along.

    ends : (e, 2) int vertex ids, canonical direction (curve parameter 0 -> 1)
    component : (e,) int; degree : (e,) int
    poles : ``poles[e]`` (d+1+extra, 3) float
    knots : interior knots where the segment crosses knot planes (none: a Bézier curve)
    loop_edge, loop_forward : (b,) int and bool per loop corner: corner c of a loop
        runs along edge ``loop_edge[c]``, in its direction if ``loop_forward[c]``
    """

    ends: np.ndarray
    component: np.ndarray
    degree: np.ndarray
    poles: PoleSets
    knots: Knots
    loop_edge: np.ndarray
    loop_forward: np.ndarray

    @classmethod
    def straight(cls, ends, component, images, loop_edge, loop_forward) -> Edges:
        """Degree-1 Bézier segments between vertex images (n, 3), no knots."""
        poles = PoleSets(len(ends))
        poles.put(np.arange(len(ends)), np.stack([images[ends[:, 0]], images[ends[:, 1]]], axis=1))
        return cls(
            ends=ends,
            component=component,
            degree=np.ones(len(ends), dtype=np.int64),
            poles=poles,
            knots=Knots.empty(len(ends)),
            loop_edge=loop_edge,
            loop_forward=loop_forward,
        )

    @property
    def count(self) -> int:
        return len(self.ends)


def point_images(
    cut: CutMesh, faces: Faces, surfaces: Surfaces, lattice: Lattice, lengths: tol.RunTolerances
) -> tuple[np.ndarray, np.ndarray]:
    """The image of every point of the cut, where its B-rep vertex goes: (n, 3)
    float, and (n,) bool where it is a compromise.

    The lattice at the point, except where its faces need not pass through that:
    a point within a plane band (``snap``, local) of a knot plane and not on it
    counts as on the plane, and the faces on either side take their own knot boxes'
    polynomials there (at a C^0 plane they differ by its distance times the
    gradient's jump); a point the weld moved (:func:`.cutting.weld_short_edges`)
    lies off the plane of a polygon it is a corner of, and that polygon's face
    passes where the point's projection goes. There the vertex is the middle of the
    box of the values its faces' surfaces take at its (u, v) in each, so that every
    face passes within half their spread (docs/design.md, "Tolerances"), and a
    compromise (``split``) where they differ by more than rounding.
    ``lengths`` : the run's tolerances (the world diagonal, the local snap distance)."""
    images = lattice.evaluate(cut.vertices)
    split = np.zeros(len(images), dtype=bool)
    suspect = np.zeros(len(images), dtype=bool)
    for a in range(3):
        b, x = lattice.breakpoints(a), cut.vertices[:, a]
        level = vertex_levels(x, b, tol.PLANE_BAND_FACTOR * lengths.local_snap)
        on = level % 2 == 0
        suspect |= on & (x != b[np.where(on, level // 2, 0)])
    loop = faces.boundary[faces.loop_order]  # per loop corner: (point, next point, group)
    point, group = loop[:, 0], loop[:, 2]
    if faces.off_plane is not None:
        suspect[point[faces.off_plane]] = True
    rows = np.nonzero(suspect[point])[0]
    if len(rows) == 0:
        return images, split
    values = surfaces.evaluate_at(group[rows], faces.loop_uv[rows])
    vid = point[rows]
    lo, hi = np.full_like(images, np.inf), np.full_like(images, -np.inf)
    np.minimum.at(lo, vid, values)
    np.maximum.at(hi, vid, values)
    vid = np.unique(vid)
    spread = max(tol.IMAGE_SPREAD_REL * lengths.diagonal, tol.rounding(images[vid]))
    split[vid] = np.linalg.norm(hi[vid] - lo[vid], axis=1) > spread
    images[vid] = 0.5 * (lo[vid] + hi[vid])
    return images, split


def make_edges(
    cut: CutMesh,
    faces: Faces,
    lattice: Lattice,
    vertex_images: np.ndarray,
    lengths: tol.RunTolerances,
    split: np.ndarray,
) -> Edges:
    """One curve per undirected boundary segment of a mesh component. Each curve
    uses the knot box of the first face listed on it on the axes that cut that face,
    and the box holding the segment's midpoint on the others; at a point whose image
    is a compromise (``split``, :func:`point_images`) the curve is the mean of the
    two faces' (their polynomials differ there)."""
    bnd, groups = faces.boundary, faces.groups
    lo = np.minimum(bnd[:, 0], bnd[:, 1])
    hi = np.maximum(bnd[:, 0], bnd[:, 1])
    comp = groups.component[bnd[:, 2]]
    ukey, first, inv = pg.unique_rows(np.stack([comp, lo, hi], axis=1))
    ends = ukey[:, 1:]
    a, b = cut.vertices[ends[:, 0]], cut.vertices[ends[:, 1]]
    fixed = groups.box[bnd[first, 2]]
    last = np.zeros(len(ukey), dtype=np.int64)
    np.maximum.at(last, inv, np.arange(len(inv)))  # the other face's segment on each edge
    other = groups.box[bnd[last, 2]]
    # each face's own segment: its ends on the face's plane (a point the weld moved is not)
    g1, g2 = bnd[first, 2], bnd[last, 2]
    a1, b1 = faces.onto_planes(a, g1), faces.onto_planes(b, g1)
    a2, b2 = faces.onto_planes(a, g2), faces.onto_planes(b, g2)
    moved = np.any((a1 != a) | (b1 != b) | (a2 != a) | (b2 != b), axis=1)
    mean = ((split[ends[:, 0]] | split[ends[:, 1]]) & np.any(other != fixed, axis=1)) | moved
    # the degree of the image along every axis any of the three segments runs along
    runs = (a != b) | (a1 != b1) | (a2 != b2)
    degree = (runs * np.asarray(lattice.degree)).sum(axis=1)
    knots = bspline.segment_knots(a, b - a, degree, lattice, fixed < 0, lengths)
    extra = knots.extra()
    poles = PoleSets(len(ends))
    for d, x in np.unique(np.stack([degree, extra], axis=1), axis=0).tolist():
        sel = np.nonzero((degree == d) & (extra == x))[0]
        ia, ib = vertex_images[ends[sel, 0]], vertex_images[ends[sel, 1]]
        kv = knots.stacked(sel, d)
        p = bspline.segment_images(lattice, a[sel], b[sel], fixed[sel], d, kv, ia, ib)
        m = np.nonzero(mean[sel])[0]
        if len(m):
            rows = sel[m]
            p[m] = 0.5 * (
                bspline.segment_images(lattice, a1[rows], b1[rows], fixed[rows], d, kv[m], ia[m], ib[m])
                + bspline.segment_images(lattice, a2[rows], b2[rows], other[rows], d, kv[m], ia[m], ib[m])
            )
        poles.put(sel, p)
    order = faces.loop_order
    return Edges(
        ends=ends,
        component=ukey[:, 0],
        degree=degree,
        poles=poles,
        knots=knots,
        loop_edge=inv[order],
        loop_forward=bnd[order, 0] == lo[order],
    )
