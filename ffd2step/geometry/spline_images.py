"""B-spline surfaces and curves across knot planes (docs/design.md, Region mode).

With a skew frame ``a = n × e_i``, ``b = n × e_j`` the i-coordinate of
``p(σ, τ) = origin + σ a + τ b`` depends on τ alone and the j-coordinate on σ
alone, so knot planes of those axes cross a planar region along iso-parameter
lines. Cut by the planes of the remaining (oblique) axis only, the image of the
region is piecewise polynomial of bidegree (p, q) on a grid of σ- and τ-lines:
a tensor-product B-spline surface. Across a plane of axis c the lattice is
C^(k_c - 1), and so is the surface along the parameter that reads c: its knot
there has multiplicity ``p - k_c + m`` (``q - k_c + m``) for a lattice knot of
multiplicity m (C^(k_c - m)), the true continuity,
with no knot left to remove. Where planes of two axes meet on the same line the
lower continuity wins. The same holds for a straight segment crossing knot
planes: its image is a B-spline curve of degree ``Σ k_m`` (over the axes it moves
along) with a knot at each crossing.

Control points come from collocation at the Greville abscissae of the knot
vector, where the Schoenberg-Whitney conditions hold: the image lies in the
spline space, so collocation reproduces it exactly (up to rounding), it is not
a fit. Parameters run over [0, 1]; interior knots are kept ragged
(:class:`Knots`), with an empty set for a Bézier patch or curve. As for Bézier
patches (:mod:`.bezier_images`), the samples are taken at offsets from the
lattice's local centre and solved as values minus its centre (docs/design.md,
"Placement").

Owns: the interior knots (:class:`Knots`) and B-spline images of planes and segments
across knot planes. Layer ``geometry``: may import the base modules (errors, tolerances,
options, sizes, facts) and ``geometry``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol
from . import bezier_images, placement
from . import polygons as pg
from .bspline_basis import collocation, greville
from .knot_planes import plane_bands
from .lattice import Lattice


@dataclass
class Knots:
    """Interior knots in (0, 1) of many clamped B-splines, ragged.

    values : (n,) float, increasing within each item; mults : (n,) int;
    offsets : (items + 1,) int, item ``i`` has knots ``offsets[i]:offsets[i+1]``
    """

    values: np.ndarray
    mults: np.ndarray
    offsets: np.ndarray

    @classmethod
    def empty(cls, count: int) -> Knots:
        return cls(np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(count + 1, dtype=np.int64))

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def of(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(values, mults) of item ``i``."""
        sl = slice(self.offsets[i], self.offsets[i + 1])
        return self.values[sl], self.mults[sl]

    def extra(self) -> np.ndarray:
        """(items,) int: the control points the interior knots add (their total multiplicity)."""
        out = np.zeros(len(self), dtype=np.int64)
        np.add.at(out, pg.polygon_of_corner(self.offsets), self.mults)
        return out

    def full(self, i: int, degree: int) -> np.ndarray:
        """The clamped knot vector of item ``i``: (degree + 1 + extra + degree + 1,) float."""
        return self.stacked(np.array([i]), degree)[0]

    def stacked(self, items: np.ndarray, degree: int) -> np.ndarray:
        """The clamped knot vectors of ``items`` (k,) int, all of one ``extra``:
        (k, 2 degree + 2 + extra) float, row i that of :meth:`full` (no loop per item)."""
        items = np.asarray(items, dtype=np.int64)
        extra = self.extra()[items]
        assert np.all(extra == (extra[0] if len(extra) else 0)), "knot vectors of one length"
        x = int(extra[0]) if len(items) else 0
        out = np.empty((len(items), 2 * degree + 2 + x))
        out[:, : degree + 1], out[:, degree + 1 + x :] = 0.0, 1.0
        if x:
            size = np.diff(self.offsets)[items]
            start = np.repeat(self.offsets[items], size) + pg.rank_in_runs(size)
            out[:, degree + 1 : degree + 1 + x] = np.repeat(self.values[start], self.mults[start]).reshape(-1, x)
        return out


def crossings(lo: np.ndarray, hi: np.ndarray, breaks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The breakpoints strictly inside each interval ``(lo, hi)``.

    lo, hi : (n,) float; breaks : (m,) sorted. Returns (item (k,) int, value (k,) float).
    """
    first = np.searchsorted(breaks, lo, side="right")
    last = np.searchsorted(breaks, hi, side="left")
    count = np.maximum(last - first, 0)
    item = np.repeat(np.arange(len(lo)), count)
    rank = pg.rank_in_runs(count)
    return item, breaks[first[item] + rank]


def crossings_outside_band(
    lo: np.ndarray, hi: np.ndarray, breaks: np.ndarray, band: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The breakpoints strictly inside each interval ``(lo, hi)`` and farther than their
    band (m,) from both ends. Returns (item (k,) int, value (k,) float)."""
    item, value = crossings(lo, hi, breaks)
    width = band[np.searchsorted(breaks, value)]
    keep = (value - width > lo[item]) & (value + width < hi[item])
    return item[keep], value[keep]


def merge_knots(item: np.ndarray, t: np.ndarray, mult: np.ndarray, count: int) -> Knots:
    """Interior knots from crossings: parameters within KNOT_MERGE of an end are the
    end; crossings of one item within KNOT_MERGE of each other are one knot with
    the larger multiplicity (the lower continuity).

    item : (k,) int; t : (k,) float parameters; mult : (k,) int; count : the number of items
    """
    keep = (t > tol.KNOT_MERGE) & (t < 1.0 - tol.KNOT_MERGE)
    item, t, mult = item[keep], t[keep], mult[keep]
    order = np.lexsort((t, item))
    item, t, mult = item[order], t[order], mult[order]
    if len(t) == 0:
        return Knots.empty(count)
    new = np.r_[True, (item[1:] != item[:-1]) | (t[1:] - t[:-1] > tol.KNOT_MERGE)]
    run = np.cumsum(new) - 1
    values = t[new]
    mults = np.zeros(len(values), dtype=np.int64)
    np.maximum.at(mults, run, mult)
    offsets = pg.offsets_from_sizes(np.bincount(item[new], minlength=count))
    return Knots(values, mults, offsets)


def segment_knots(start, delta, degree_of_item, lattice: Lattice, select, lengths: tol.RunTolerances) -> Knots:
    """Interior knots where the lines ``start + t delta``, t in (0, 1), cross the knot
    planes of the axes ``select`` (n, 3) bool allows, with multiplicity
    ``degree - k_axis + m`` for a lattice knot of multiplicity m (C^(k_axis - m)
    there, see above). A plane within its band (:func:`.knot_planes.plane_bands`) of an
    end along its axis is not crossed: the cut counts that end as on the plane
    (:mod:`.cutting`).

    start, delta : (n, 3) float; degree_of_item : (n,) int; select : (n, 3) bool
    """
    n = len(start)
    bands = plane_bands(lattice, lengths)
    items, ts, mults = [], [], []
    for a in range(3):
        rows = np.nonzero(select[:, a] & (delta[:, a] != 0))[0]
        end = start[rows, a] + delta[rows, a]
        lo, hi = np.minimum(start[rows, a], end), np.maximum(start[rows, a], end)
        item, value = crossings_outside_band(lo, hi, lattice.breakpoints(a), bands[a])
        r = rows[item]
        # a knot of multiplicity m leaves the lattice C^(k - m) there
        t_a = lattice.knots[a]
        knot_mult = np.searchsorted(t_a, value, "right") - np.searchsorted(t_a, value, "left")
        items.append(r)
        ts.append((value - start[r, a]) / delta[r, a])
        mults.append(degree_of_item[r] - lattice.degree[a] + knot_mult)
    return merge_knots(np.concatenate(items), np.concatenate(ts), np.concatenate(mults), n)


def spans_where_free(
    lattice: Lattice, points: np.ndarray, fixed: np.ndarray, about: np.ndarray | None = None
) -> np.ndarray:
    """Knot boxes for evaluation: ``fixed`` (..., 3) int where >= 0 (the slab of an
    oblique axis, generalized de Boor-Cox), else the box containing the point; the
    lookup runs only for rows with an uncut axis. points : (..., 3) float, local, or
    offsets from the local point ``about`` (3,)."""
    shape = fixed.shape
    fixed, points = fixed.reshape(-1, 3), points.reshape(-1, 3)
    out = fixed.copy()
    free = np.any(fixed < 0, axis=1)
    if np.any(free):
        out[free] = np.where(fixed[free] >= 0, fixed[free], lattice.find_spans(points[free], about))
    return out.reshape(shape)


def surface_images(
    lattice: Lattice,
    corner: np.ndarray,
    du: np.ndarray,
    dv: np.ndarray,
    fixed: np.ndarray,
    bidegree: tuple[int, int],
    knots_u: np.ndarray,
    knots_v: np.ndarray,
) -> np.ndarray:
    """Control points of the images of parallelograms as B-spline surfaces of one
    shape: the one interpolation of the core (a Bézier patch is a B-spline surface
    without interior knots; docs/design.md, "One spline path").

    corner, du, dv : (g, 3) float, the parallelogram (u, v over [0, 1]), ``corner``
        as an offset from the lattice's :attr:`~.Lattice.local_centre`
    fixed : (g, 3) int, the knot span of each axis the surface keeps (-1: follow the
        point); a surface without interior knots lies in one knot box and keeps all three
    knots_u : (g, mu), knots_v : (g, mv) clamped knot vectors (:meth:`Knots.stacked`)
    Returns (g, mu - p - 1, mv - q - 1, 3) float.

    Without interior knots the samples are equispaced and the paper's constant
    inverses solve them (Eq. 3-4, :func:`.bezier_images.interpolate_surfaces`); with
    them, collocation at the Greville abscissae (the module docstring).
    """
    p, q = bidegree
    if knots_u.shape[1] == 2 * (p + 1) and knots_v.shape[1] == 2 * (q + 1):
        assert np.all(fixed >= 0), "a Bézier patch lies in one knot box"
        return bezier_images.interpolate_surfaces(lattice, corner, du, dv, fixed, bidegree)
    su, sv = greville(knots_u, p), greville(knots_v, q)
    pts = (
        corner[:, None, None, :]
        + su[:, :, None, None] * du[:, None, None, :]
        + sv[:, None, :, None] * dv[:, None, None, :]
    )
    about = lattice.local_centre
    spans = spans_where_free(lattice, pts, np.broadcast_to(fixed[:, None, None, :], pts.shape), about)
    samples = lattice.evaluate(pts.reshape(-1, 3), spans.reshape(-1, 3), about=about, relative=True)
    inv_u = np.linalg.inv(collocation(knots_u, p, su))
    inv_v = np.linalg.inv(collocation(knots_v, q, sv))
    poles = np.einsum("gia,gabx,gjb->gijx", inv_u, samples.reshape(pts.shape), inv_v, optimize=True)
    return placement.shift(poles, lattice.centre)


def segment_images(
    lattice: Lattice,
    start: np.ndarray,
    end: np.ndarray,
    fixed: np.ndarray,
    degree: int,
    knots: np.ndarray,
    start_image: np.ndarray,
    end_image: np.ndarray,
) -> np.ndarray:
    """Control points of the images of segments as B-spline curves of one shape: the
    one interpolation of the core's edges (a Bézier curve is one without interior knots).

    start, end : (e, 3) float local pre-image ends; fixed : (e, 3) int, the knot span of
        each axis the curve keeps (-1: that of the midpoint, for a curve without
        interior knots; else follow the point); knots : (e, m) clamped knot vectors
    start_image, end_image : (e, 3) float, the vertex images, set as the end poles
    Returns (e, m - degree - 1, 3) float.
    """
    if knots.shape[1] == 2 * (degree + 1):
        box = spans_where_free(lattice, 0.5 * (start + end), fixed)
        return bezier_images.interpolate_segments(lattice, start, end, box, degree, start_image, end_image)
    t = greville(knots, degree)
    about, centre = lattice.local_centre, lattice.centre
    pts = placement.shift(start, -about)[:, None, :] + t[..., None] * (end - start)[:, None, :]
    spans = spans_where_free(lattice, pts, np.broadcast_to(fixed[:, None, :], pts.shape), about)
    samples = lattice.evaluate(pts.reshape(-1, 3), spans.reshape(-1, 3), about=about, relative=True)
    samples = samples.reshape(pts.shape)
    samples[:, 0], samples[:, -1] = placement.shift(start_image, -centre), placement.shift(end_image, -centre)
    poles = placement.shift(np.linalg.solve(collocation(knots, degree, t), samples), centre)
    poles[:, 0], poles[:, -1] = start_image, end_image
    return poles


def surface_eval(
    poles: np.ndarray,
    knots_u: np.ndarray,
    knots_v: np.ndarray,
    bidegree: tuple[int, int],
    u,
    v,
    centre: np.ndarray | None = None,
) -> np.ndarray:
    """One B-spline surface at points: poles (nu, nv, 3), u, v (s,) -> (s, 3); the
    sum about ``centre`` (3,) if given (docs/design.md, "Placement")."""
    p, q = bidegree
    bu = collocation(knots_u[None], p, np.asarray(u, dtype=float)[None])[0]
    bv = collocation(knots_v[None], q, np.asarray(v, dtype=float)[None])[0]
    if centre is None:
        return np.einsum("sa,sb,abx->sx", bu, bv, poles)
    return placement.shift(np.einsum("sa,sb,abx->sx", bu, bv, placement.shift(poles, -centre)), centre)
