"""Stage 6: one surface per group, the exact image of its parameter rectangle.

A Bézier patch of the group's bidegree by interpolation (paper Sect. 3.4, Eq. (3)
and (4)) where no knot plane crosses the group, a B-spline surface by collocation
(:mod:`.spline_images`) where the planes of σ-only or τ-only axes cross it (region mode:
docs/design.md, "Region mode"). Batched per shape class, no loop per surface.

Owns: :class:`Surfaces`, :func:`make_surfaces` (stage 6). Layer ``core``: may import
base, ``geometry``, ``io``, ``mesh`` and the core stages that run before it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import tolerances as tol
from ..geometry import placement
from ..geometry import spline_images as bspline
from ..geometry.bezier_images import PoleSets, bernstein_basis
from ..geometry.lattice import Lattice
from ..geometry.spline_images import Knots
from .faces import Groups


@dataclass(frozen=True, kw_only=True)
class Surfaces:
    """The surfaces of ``g`` groups, over (u, v) in [0, 1]^2.

    bidegree : (g, 2) int
    poles : ``poles[g]`` (p+1+extra_u, q+1+extra_v, 3) float, u along the frame's a, v along b
    u_knots, v_knots : interior knots in u and v (none: a Bézier patch)
    centre : (3,) float, the point the surfaces are evaluated about (the lattice's
        :attr:`~.Lattice.centre`: docs/design.md, "Placement")
    """

    bidegree: np.ndarray
    poles: PoleSets
    u_knots: Knots
    v_knots: Knots
    centre: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @classmethod
    def bilinear(cls, poles: np.ndarray) -> Surfaces:
        """Flat (1, 1) Bézier patches, no knots: poles (g, 2, 2, 3)."""
        n = len(poles)
        sets = PoleSets(n)
        sets.put(np.arange(n), poles)
        return cls(bidegree=np.ones((n, 2), dtype=np.int64), poles=sets, u_knots=Knots.empty(n), v_knots=Knots.empty(n))

    @property
    def count(self) -> int:
        return len(self.bidegree)

    def knot_vectors(self, g: int) -> tuple[np.ndarray, np.ndarray]:
        """The clamped knot vectors (u, v) of surface ``g``."""
        p, q = (int(x) for x in self.bidegree[g])
        return self.u_knots.full(g, p), self.v_knots.full(g, q)

    def evaluate(self, g: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Surface ``g`` at parameters: u, v (s,) -> (s, 3)."""
        ku, kv = self.knot_vectors(g)
        return bspline.surface_eval(self.poles[g], ku, kv, tuple(self.bidegree[g]), u, v, self.centre)

    def evaluate_at(self, group: np.ndarray, uv: np.ndarray) -> np.ndarray:
        """Each row's surface at its parameters: group (s,) int, uv (s, 2) -> (s, 3).
        Bézier patches batched per bidegree, B-spline surfaces one by one (a loop
        per surface, none per point); sums about :attr:`centre`."""
        got = np.empty((len(group), 3))
        knotted = (self.u_knots.extra() + self.v_knots.extra())[group] > 0
        bez = np.nonzero(~knotted)[0]
        for pos, poles in self.poles.classes(group[bez]):
            rows = bez[pos]
            bu = bernstein_basis(poles.shape[1] - 1, uv[rows, 0])
            bv = bernstein_basis(poles.shape[2] - 1, uv[rows, 1])
            got[rows] = placement.shift(
                np.einsum("sa,sb,sabx->sx", bu, bv, placement.shift(poles, -self.centre)), self.centre
            )
        rest = np.nonzero(knotted)[0]
        order = rest[np.argsort(group[rest], kind="stable")]
        gs = group[order]
        starts = np.flatnonzero(np.r_[True, gs[1:] != gs[:-1], True]).tolist() if len(gs) else []
        for lo, hi in zip(starts[:-1], starts[1:]):
            m = order[lo:hi]
            got[m] = self.evaluate(int(gs[lo]), uv[m, 0], uv[m, 1])
        return got

    def control_point_count(self) -> int:
        nu = self.bidegree[:, 0] + 1 + self.u_knots.extra()
        nv = self.bidegree[:, 1] + 1 + self.v_knots.extra()
        return int((nu * nv).sum())


def make_surfaces(
    lattice: Lattice,
    groups: Groups,
    knotted: bool,
    lengths: tol.RunTolerances,
    identity: np.ndarray | None = None,
) -> Surfaces:
    """The groups' surfaces. ``knotted``: knot planes that do not cut a group become
    interior knots of its surface (region mode); otherwise every plane cut it and
    each surface is a Bézier patch. ``identity`` (g,) bool: the groups over which the
    lattice is the identity (:func:`.regions.identity_regions`, bidegree 1x1): their
    surface is their own parallelogram in world coordinates, no knots. ``lengths``:
    the run's tolerances (the knot planes' bands, :func:`.knot_planes.plane_bands`)."""
    corner, du, dv = groups.sides()
    offset = groups.sides(about=lattice.local_centre)[0]  # the corners, as the interpolation takes them
    n, bidegree = groups.count, groups.bidegree
    identity = np.zeros(n, dtype=bool) if identity is None else np.asarray(identity, dtype=bool)
    knotted = (np.asarray(knotted, dtype=bool) & ~identity)[:, None]
    if np.any(knotted):  # σ-only planes cross along u, τ-only ones along v; oblique ones cut
        u_knots = bspline.segment_knots(corner, du, bidegree[:, 0], lattice, (dv == 0) & knotted, lengths)
        v_knots = bspline.segment_knots(corner, dv, bidegree[:, 1], lattice, (du == 0) & knotted, lengths)
    else:
        u_knots, v_knots = Knots.empty(n), Knots.empty(n)
    poles = PoleSets(n)
    eu, ev = u_knots.extra(), v_knots.extra()
    shape = np.concatenate([bidegree, eu[:, None], ev[:, None]], axis=1)
    # the knot box of a Bézier patch: its own where cut, else the one holding its centre
    box = bspline.spans_where_free(lattice, corner + 0.5 * du + 0.5 * dv, groups.box)
    if np.any(identity):
        sel = np.nonzero(identity)[0]
        local = corner[sel, None, None] + np.array([0.0, 1.0])[:, None, None] * du[sel, None, None]
        local = local + np.array([0.0, 1.0])[None, :, None] * dv[sel, None, None]
        poles.put(sel, lattice.frame.to_world(local))  # (s, 2, 2, 3): the identity, exactly
    # the knot box of a Bézier patch (all three axes kept), the kept spans of the rest
    keep = np.where(((eu == 0) & (ev == 0))[:, None], box, groups.box)
    for cls in np.unique(shape[~identity], axis=0):
        sel = np.nonzero(np.all(shape == cls, axis=1) & ~identity)[0]
        p, q = (int(x) for x in cls[:2])
        ku, kv = u_knots.stacked(sel, p), v_knots.stacked(sel, q)
        poles.put(sel, bspline.surface_images(lattice, offset[sel], du[sel], dv[sel], keep[sel], (p, q), ku, kv))
    return Surfaces(bidegree=bidegree, poles=poles, u_knots=u_knots, v_knots=v_knots, centre=lattice.centre)
