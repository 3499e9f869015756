"""The lattice's inverse: which point of space a world point is the image of, and
the pre-image plane of a face (docs/design.md, "Verification").

The deformation maps a world point x to R(to_local(x)) inside the lattice's box and
leaves it where it is outside (:meth:`.Lattice.deform`). Its inverse at a world
point w is found by a damped Newton iteration on R in local coordinates, started
at the nearest point of a grid of R's values (a few per knot span and axis), all
points at once, again from the next nearest where it does not converge. Each step
solves J dx = R(x) - w and halves the step until the residual falls; a point stops
when its residual stops falling. Iterates may leave the box, where its boundary
boxes' polynomials go on. A point has converged when the residual is within
:data:`.tolerances.INVERSE_RESIDUAL_REL` of the scale at a point of the box; a point
not converged whose local coordinates lie outside the box is its own pre-image (the
identity there).

An exact face's surface is S = R o P with P(u, v) = O + u A + v B affine (the face's
plane, in its parameterization): inverting R at three (u, v) points of the face gives
P, which a route of its own (the input polygons' planes) can then be compared with.

Owns: the lattice's inverse, :class:`PreimagePlanes`. Layer ``checks``: may import base,
``geometry``, ``io``, ``mesh``, ``core``, ``cad``, ``occ_impl`` and ``checks``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol
from ..core.local import box_diagonal
from ..geometry.lattice import Lattice

#: Newton steps at most, and step halvings at most within one.
MAX_STEPS = 60
MAX_HALVINGS = 30
#: A point stops once its residual is this share of :func:`residual_bound` (1e-15 of
#: the box's scale: rounding), where further steps only move its last digits.
ROUNDING_SHARE = 1e-3
#: Grid points per knot span and axis for the starting guesses (ends shared).
GRID_PER_SPAN = 3
#: Starting points tried at most per point, nearest first.
STARTS = 4
#: Points times grid points compared at once for the starting guesses.
_NEAREST_CHUNK = 4_000_000


def _grid(lattice: Lattice) -> np.ndarray:
    """(g, 3) float local points: GRID_PER_SPAN + 1 per knot span and axis, ends shared."""
    axes = []
    for a in range(3):
        b = lattice.breakpoints(a)
        f = np.arange(GRID_PER_SPAN) / GRID_PER_SPAN
        axes.append(np.r_[(b[:-1, None] + (b[1:] - b[:-1])[:, None] * f).ravel(), b[-1]])
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def _nearest(values: np.ndarray, points: np.ndarray, k: int) -> np.ndarray:
    """(n, k) int: the rows of ``values`` (g, 3) nearest each of ``points`` (n, 3),
    nearest first, or nearly so: distances in single precision, about the values'
    centre (a starting guess needs no more)."""
    k = min(k, len(values))
    out = np.empty((len(points), k), dtype=np.int64)
    per = max(1, _NEAREST_CHUNK // max(len(values), 1))
    centre = values.mean(axis=0)
    vals = (values - centre).astype(np.float32)
    half_vv = 0.5 * np.einsum("ij,ij->i", vals, vals)
    for lo in range(0, len(points), per):
        p = (points[lo : lo + per] - centre).astype(np.float32)
        score = p @ vals.T
        np.subtract(half_vv[None, :], score, out=score)
        part = np.argpartition(score, k - 1, axis=1)[:, :k] if k < len(values) else np.tile(np.arange(k), (len(p), 1))
        order = np.argsort(np.take_along_axis(score, part, axis=1), axis=1)
        out[lo : lo + per] = np.take_along_axis(part, order, axis=1)
    return out


def residual_bound(lattice: Lattice) -> float:
    """The residual |R(x) - w| under which a pre-image counts as found: relative to the
    box's diagonal and to the control points' magnitude (R is evaluated from them, so
    its rounding grows with their distance from the origin)."""
    return tol.INVERSE_RESIDUAL_REL * (box_diagonal(lattice) + float(np.abs(lattice.control_points).max()))


def invert(lattice: Lattice, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World points -> (local pre-images (n, 3) float, converged (n,) bool) under
    the deformation (R inside the box, the identity outside).

    Newton starts at the nearest grid point where R does not fold (det J > 0); a
    point it does not converge from starts again at the next nearest, up to
    :data:`STARTS` times (a lattice may fold near its box's edges, and a start
    there leads away).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    box = lattice.box
    grid = _grid(lattice)
    unfolded = lattice.jacobian_determinant(grid) > 0
    if unfolded.any():
        grid = grid[unfolded]
    starts = _nearest(lattice.evaluate(grid), points, STARTS)
    x = grid[starts[:, 0]]
    converged = np.zeros(len(points), dtype=bool)
    for attempt in range(starts.shape[1]):
        todo = np.nonzero(~converged)[0]
        if not len(todo):
            break
        xt, ok = _newton(lattice, grid[starts[todo, attempt]], points[todo])
        better = ok | (attempt == 0)
        x[todo[better]] = xt[better]
        converged[todo] = ok
    # outside the box the deformation is the identity: a point not found inside whose
    # local coordinates lie outside is its own pre-image
    local = lattice.frame.to_local(points)
    outside = ~np.all((local >= box[0]) & (local <= box[1]), axis=1)
    own = ~converged & outside
    x[own] = local[own]
    return x, converged | own


def _newton(lattice: Lattice, x: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Damped Newton from ``x`` (n, 3) local towards R(x) = ``points`` (n, 3) world:
    (x (n, 3), converged (n,) bool). Iterates may leave the box, where the boundary
    boxes' polynomials go on (a pre-image near a face of the box is often reached
    from outside), but not far; a solution outside the box (beyond rounding) is the
    polynomials', not R's, and has not converged."""
    box = lattice.box
    room = np.array([box[0] - (box[1] - box[0]), box[1] + (box[1] - box[0])])
    settled = ROUNDING_SHARE * residual_bound(lattice)  # Newton's steps beyond move rounding only
    x = x.copy()
    r = lattice.evaluate(x) - points
    err = np.linalg.norm(r, axis=1)
    active = np.arange(len(points))
    for _ in range(MAX_STEPS):
        if not len(active):
            break
        xa, ra, ea = x[active], r[active], err[active]
        jac = lattice.jacobian(xa)
        ok = np.abs(np.linalg.det(jac)) > 0
        step = np.zeros_like(xa)
        step[ok] = np.linalg.solve(jac[ok], ra[ok][..., None])[..., 0]
        improved = np.zeros(len(active), dtype=bool)
        scale = np.ones(len(active))
        trial_x, trial_r, trial_e = xa.copy(), ra.copy(), ea.copy()
        todo = np.nonzero(ok)[0]
        for _ in range(MAX_HALVINGS):
            if not len(todo):
                break
            cand = np.clip(xa[todo] - scale[todo, None] * step[todo], room[0], room[1])
            cr = lattice.evaluate(cand) - points[active[todo]]
            ce = np.linalg.norm(cr, axis=1)
            better = ce < ea[todo]
            done = todo[better]
            trial_x[done], trial_r[done], trial_e[done] = cand[better], cr[better], ce[better]
            improved[done] = True
            todo = todo[~better]
            scale[todo] *= 0.5
        x[active], r[active], err[active] = trial_x, trial_r, trial_e
        # a point whose residual no longer falls has stopped; so has one at rounding
        active = active[improved & (trial_e > settled)]
    # the box's own rounding: its coordinates' magnitude counts, not only its size
    slack = tol.BOX_SLACK_REL * (float(np.linalg.norm(box[1] - box[0])) + float(np.abs(box).max()))
    within = np.all((x >= box[0] - slack) & (x <= box[1] + slack), axis=1)
    return np.clip(x, box[0], box[1]), (err <= residual_bound(lattice)) & within


@dataclass(frozen=True, kw_only=True)
class PreimagePlanes:
    """P(u, v) = origin + u du + v dv per face, in world coordinates.

    origin, du, dv : (f, 3) float; points : (f, 3, 3) float, the pre-images of the
    three (u, v) points; converged : (f,) bool, all three found
    """

    origin: np.ndarray
    du: np.ndarray
    dv: np.ndarray
    points: np.ndarray
    converged: np.ndarray

    @property
    def area_factor(self) -> np.ndarray:
        """(f,) float: world area of P's image of the unit (u, v) square, |du x dv|."""
        return np.linalg.norm(np.cross(self.du, self.dv), axis=1)

    @property
    def normal(self) -> np.ndarray:
        """(f, 3) float unit normal du x dv / |du x dv| (zero where that vanishes)."""
        n = np.cross(self.du, self.dv)
        size = np.linalg.norm(n, axis=1, keepdims=True)
        return np.divide(n, size, out=np.zeros_like(n), where=size > 0)


def preimage_planes(lattice: Lattice, uv: np.ndarray, images: np.ndarray) -> PreimagePlanes:
    """The affine P with S = R o P of each face, from three points of it.

    uv : (f, 3, 2) float, three (u, v) points of each face, not on one line
    images : (f, 3, 3) float, the face's surface S at them (world)
    """
    uv = np.asarray(uv, dtype=float).reshape(-1, 3, 2)
    local, ok = invert(lattice, np.asarray(images, dtype=float).reshape(-1, 3))
    pts = lattice.frame.to_world(local).reshape(-1, 3, 3)
    duv = uv[:, 1:] - uv[:, :1]  # (f, 2, 2): rows (du, dv) of points 1 and 2 from point 0
    dp = pts[:, 1:] - pts[:, :1]  # (f, 2, 3)
    det = duv[:, 0, 0] * duv[:, 1, 1] - duv[:, 0, 1] * duv[:, 1, 0]
    good = det != 0
    inv = np.zeros_like(duv)
    inv[good] = np.linalg.inv(duv[good])
    ab = np.einsum("fij,fjk->fik", inv, dp)  # [A; B] with dp = duv @ [A; B]
    du, dv = ab[:, 0], ab[:, 1]
    origin = pts[:, 0] - uv[:, 0, :1] * du - uv[:, 0, 1:] * dv
    return PreimagePlanes(origin=origin, du=du, dv=dv, points=pts, converged=ok.reshape(-1, 3).all(axis=1) & good)
