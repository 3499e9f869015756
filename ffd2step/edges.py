"""Stage 7: one exact curve per boundary segment, shared by the two faces on it.

The image of a straight segment inside one knot box is a Bézier curve of degree
``Σ k_m`` over the axes it moves along (paper Sect. 3.4.2); where it crosses knot
planes that cut neither face on it (region mode) it is a B-spline curve with a
knot at each crossing (:mod:`.bspline`). Both ends are the vertices' images, so
neighbouring curves meet bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import bspline, interpolation
from . import polygons as pg
from .bspline import Knots
from .cutting import CutMesh
from .faces import Faces
from .interpolation import PoleSets
from .lattice import Lattice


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

    def evaluate(self, e: int, t: np.ndarray) -> np.ndarray:
        """Edge ``e``'s curve at parameters t (s,) -> (s, 3)."""
        d = int(self.degree[e])
        return bspline.curve_eval(self.poles[e], self.knots.full(e, d), d, t)


def make_edges(cut: CutMesh, faces: Faces, lattice: Lattice, vertex_images: np.ndarray, snap: float) -> Edges:
    """One curve per undirected boundary segment of a mesh component. Each curve
    uses the knot box of the first face listed on it on the axes that cut that face,
    and the box holding the segment's midpoint on the others."""
    bnd, groups = faces.boundary, faces.groups
    lo = np.minimum(bnd[:, 0], bnd[:, 1])
    hi = np.maximum(bnd[:, 0], bnd[:, 1])
    comp = groups.component[bnd[:, 2]]
    ukey, first, inv = pg.unique_rows(np.stack([comp, lo, hi], axis=1))
    ends = ukey[:, 1:]
    a, b = cut.vertices[ends[:, 0]], cut.vertices[ends[:, 1]]
    fixed = groups.box[bnd[first, 2]]
    box = bspline.spans_where_free(lattice, 0.5 * (a + b), fixed)
    degree = ((a != b) * np.asarray(lattice.degree)).sum(axis=1)
    knots = bspline.segment_knots(a, b - a, degree, lattice, fixed < 0, snap)
    extra = knots.extra()
    poles = PoleSets(len(ends))
    for d, x in np.unique(np.stack([degree, extra], axis=1), axis=0).tolist():
        sel = np.nonzero((degree == d) & (extra == x))[0]
        ia, ib = vertex_images[ends[sel, 0]], vertex_images[ends[sel, 1]]
        if x == 0:
            poles.put(sel, interpolation.interpolate_segments(lattice, a[sel], b[sel], box[sel], d, ia, ib))
        else:
            kv = np.stack([knots.full(i, d) for i in sel.tolist()])
            poles.put(sel, bspline.interpolate_spline_segments(lattice, a[sel], b[sel], fixed[sel], d, kv, ia, ib))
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
