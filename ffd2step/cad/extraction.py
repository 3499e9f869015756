"""Bézier extraction of B-splines and the way back (docs/design.md, "CAD parts").

A clamped B-spline (rational ones in homogeneous form: the weights are one more
component, and knot insertion acts on homogeneous points) becomes one Bézier piece
per knot span by inserting every interior knot until its multiplicity is the
degree (Boehm's algorithm, Piegl and Tiller A5.1, vectorized over the other axes of
the pole array). Extra breakpoints (a face's parameter range, a trimmed edge's
range) are inserted the same way, so that the pieces kept are exactly those inside
them. :func:`from_pieces` writes pieces back as a B-spline with knots of
multiplicity equal to the degree: the same parameter, C^0 between pieces in the
representation (the function itself keeps the smoothness it has).
:func:`smooth_bspline` writes them with the multiplicity their homogeneous
continuity allows (degree minus continuity), the poles the least-squares solution
of knot insertion back to the pieces (exact where the pieces are that smooth),
checked against the pieces; a break the check fails at keeps the multiplicity of
the degree.

Owns: Bézier extraction of B-splines, knot insertion, pieces back to a B-spline. Layer
``cad``: may import base, ``geometry``, ``io``, ``mesh``, ``core`` and ``cad`` (numpy
only, no Open CASCADE).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from ..tolerances import DOMAIN_SLACK_REL


@dataclass(frozen=True, kw_only=True)
class Pieces:
    """Bézier pieces of a B-spline along one axis.

    breaks : (m + 1,) float
        Increasing breakpoints: piece i is the B-spline on [breaks[i], breaks[i+1]],
        in its local parameter (x - breaks[i]) / (breaks[i+1] - breaks[i]).
    coefficients : (m, degree + 1, *rest) float
        The Bernstein coefficients of each piece (the rest of the pole array's axes
        after the one extracted).

    continuity : (m - 1,) int
        At each interior break, the degree minus the multiplicity the break had as a
        knot of the B-spline: how many derivatives are continuous there.
    """

    breaks: np.ndarray
    coefficients: np.ndarray
    continuity: np.ndarray | None = None

    @property
    def degree(self) -> int:
        return int(self.coefficients.shape[1]) - 1


def _check_clamped(knots: np.ndarray, degree: int, npoles: int) -> None:
    if knots.ndim != 1 or len(knots) != npoles + degree + 1:
        raise GeometryError(f"a B-spline of degree {degree} and {npoles} poles needs {npoles + degree + 1} knots")
    if np.any(np.diff(knots) < 0):
        raise GeometryError("B-spline knots must not decrease")
    if np.any(knots[: degree + 1] != knots[0]) or np.any(knots[-degree - 1 :] != knots[-1]):
        raise GeometryError("B-spline knots must be clamped (degree + 1 equal values at each end)")
    _, mult = np.unique(knots[degree + 1 : -degree - 1], return_counts=True)
    if mult.size and mult.max() > degree:
        raise GeometryError(f"an interior knot repeats more than the degree {degree}")


def insert_knot(knots: np.ndarray, degree: int, poles: np.ndarray, x: float, times: int) -> tuple:
    """Insert ``x`` ``times`` times (Piegl and Tiller A5.1): (knots', poles').

    knots : (n + degree + 1,); poles : (n, *rest) -> (n + times + degree + 1,), (n + times, *rest)
    """
    knots = np.asarray(knots, dtype=float)
    poles = np.asarray(poles, dtype=float)
    if times <= 0:
        return knots, poles
    p = degree
    n = len(poles)
    k = int(np.searchsorted(knots, x, side="right")) - 1  # span: knots[k] <= x < knots[k+1]
    k = min(max(k, p), n - 1)
    s = int(np.sum(knots == x))
    if s + times > p:
        raise GeometryError(f"knot {x} would repeat more than the degree {p}")
    new_knots = np.concatenate([knots[: k + 1], np.full(times, x), knots[k + 1 :]])
    out = np.empty((n + times,) + poles.shape[1:])
    out[: k - p + 1] = poles[: k - p + 1]
    out[k - s + times :] = poles[k - s :]
    tmp = poles[k - p : k - s + 1].copy()
    for j in range(1, times + 1):
        lo = k - p + j
        for i in range(p - j - s + 1):
            alpha = (x - knots[lo + i]) / (knots[i + k + 1] - knots[lo + i])
            tmp[i] = alpha * tmp[i + 1] + (1.0 - alpha) * tmp[i]
        out[lo] = tmp[0]
        out[k + times - j - s] = tmp[p - j - s]
    last = k - p + times
    out[last + 1 : k - s] = tmp[1 : k - s - last]
    return new_knots, out


def bezier_pieces(
    knots: np.ndarray,
    degree: int,
    poles: np.ndarray,
    axis: int = 0,
    lo: float | None = None,
    hi: float | None = None,
) -> Pieces:
    """The Bézier pieces of a clamped B-spline along ``axis`` of its pole array, those
    in [lo, hi] only (default: the whole domain), ``lo`` and ``hi`` made breakpoints.

    knots : (n + degree + 1,) float; poles : (..., n, ...) with n along ``axis``
    """
    knots = np.asarray(knots, dtype=float)
    poles = np.moveaxis(np.asarray(poles, dtype=float), axis, 0)
    _check_clamped(knots, degree, len(poles))
    a, b = float(knots[0]), float(knots[-1])
    lo = a if lo is None else float(lo)
    hi = b if hi is None else float(hi)
    # a range past the domain by rounding (Open CASCADE's splitter makes such pcurves)
    # is the domain, its ends kept as the pieces' ends: the curve moves by that rounding
    slack = DOMAIN_SLACK_REL * (b - a)
    ends = (lo, hi)
    lo, hi = (a if a - slack <= lo < a else lo), (b if b < hi <= b + slack else hi)
    if not (a <= lo < hi <= b):
        raise GeometryError(f"the range [{ends[0]}, {ends[1]}] is not inside the B-spline's domain [{a}, {b}]")
    values, counts = np.unique(knots, return_counts=True)
    given = dict(zip(values.tolist(), counts.tolist()))
    inner = [v for v in values.tolist() if a < v < b]
    for extra in (lo, hi):
        if a < extra < b and extra not in inner:
            inner.append(extra)
    for x in sorted(inner):
        have = int(np.sum(knots == x))
        knots, poles = insert_knot(knots, degree, poles, x, degree - have)
    breaks = np.array([a, *sorted(inner), b])
    m = len(breaks) - 1
    idx = np.arange(m)[:, None] * degree + np.arange(degree + 1)
    coeffs = poles[idx]  # (m, degree + 1, *rest)
    keep = (breaks[:-1] >= lo) & (breaks[1:] <= hi)
    first = int(np.argmax(keep))
    count = int(keep.sum())
    kept = breaks[first : first + count + 1].copy()
    kept[0], kept[-1] = min(kept[0], ends[0]), max(kept[-1], ends[1])
    continuity = np.array([degree - given.get(x, 0) for x in kept[1:-1].tolist()], dtype=np.int64)
    return Pieces(breaks=kept, coefficients=coeffs[first : first + count], continuity=continuity)


def from_pieces(breaks: np.ndarray, coefficients: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bézier pieces -> (knots, poles) of one B-spline of their degree p, interior
    knots of multiplicity p (the pieces must meet: the last coefficient of one is the
    first of the next; the mean of the two is taken, equal to rounding).

    breaks : (m + 1,); coefficients : (m, p + 1, *rest) -> knots (m p + p + 2,), poles (m p + 1, *rest)
    """
    coefficients = np.asarray(coefficients, dtype=float)
    m, p1 = coefficients.shape[:2]
    p = p1 - 1
    poles = np.empty((m * p + 1,) + coefficients.shape[2:])
    for i in range(m):
        poles[i * p : i * p + p + 1] = coefficients[i]
    for i in range(1, m):
        poles[i * p] = 0.5 * (coefficients[i - 1, -1] + coefficients[i, 0])
    breaks = np.asarray(breaks, dtype=float)
    knots = np.concatenate([np.full(p + 1, breaks[0]), np.repeat(breaks[1:-1], p), np.full(p + 1, breaks[-1])])
    return knots, poles


def _insertion_matrix(knots: np.ndarray, degree: int, extra: list[float]) -> np.ndarray:
    """(n + len(extra), n): the poles after inserting ``extra`` into a B-spline of
    ``knots`` (n poles) as a linear map of the poles before, every row at once: the
    discrete B-splines of the Oslo algorithm (Cohen, Lyche and Riesenfeld 1980), the
    Cox-de Boor recursion on the old knots with the refined knot ``tau[i + d]`` at
    degree d, on the old span holding ``tau[i]`` (convex steps, as Boehm's).

    knots : (n + degree + 1,) float; extra : values inside the domain
    """
    t = np.asarray(knots, dtype=float)
    p = int(degree)
    n = len(t) - p - 1
    tau = np.sort(np.concatenate([t, np.asarray(extra, dtype=float)]))
    rows = len(tau) - p - 1
    mu = np.clip(np.searchsorted(t, tau[:rows], side="right") - 1, p, n - 1)  # (rows,)
    a = np.arange(p + 2)
    j = mu[:, None] - p + a[None, :]  # (rows, p + 2): old basis index of each slot
    alpha = np.zeros((rows, p + 2))
    alpha[:, p] = 1.0  # degree 0: the span's own basis function

    def omega(jj, d, x):  # (x - t_j) / (t_{j+d} - t_j), 0 over an empty span
        lo, hi = t[np.clip(jj, 0, len(t) - 1)], t[np.clip(jj + d, 0, len(t) - 1)]
        span = hi - lo
        return np.divide(x - lo, span, out=np.zeros_like(span), where=span > 0)

    for d in range(1, p + 1):
        x = tau[np.arange(rows) + d][:, None]
        jj = j[:, p - d : p + 1]
        new = omega(jj, d, x) * alpha[:, p - d : p + 1] + (1.0 - omega(jj + 1, d, x)) * alpha[:, p - d + 1 : p + 2]
        alpha[:, p - d : p + 1] = new
    out = np.zeros((rows, n))
    out[np.arange(rows)[:, None], j[:, : p + 1]] = alpha[:, : p + 1]
    return out


def banded_lstsq(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The least-squares solution of ``a x = b`` for a matrix of full column rank
    whose rows' nonzeros lie in a band (a knot insertion matrix: each new pole a
    combination of consecutive old ones): Householder QR a block of columns (the
    band's width) at a time, of the rows the block reaches and the triangle the
    blocks before left, the rows that QR zeroes dropped (they only hold the residual;
    Lawson and Hanson, "Solving Least Squares Problems", Ch. 27), then back
    substitution by blocks: the dense ``lstsq``'s result to rounding, in time
    linear in the columns.

    a : (N, n) float, N >= n; b : (N, r) float -> (n, r)
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    rows, n = a.shape
    nonzero = a != 0.0
    # how far down each column and right along each row reaches, made monotone: a
    # block's rows and their fill-in stay inside these
    last_row = np.maximum.accumulate(np.where(nonzero.any(axis=0), rows - 1 - np.argmax(nonzero[::-1], axis=0), 0))
    last_col = np.maximum.accumulate(np.where(nonzero.any(axis=1), n - 1 - np.argmax(nonzero[:, ::-1], axis=1), 0))
    block = max(1, int(np.max(last_col - np.argmax(nonzero, axis=1))) + 1)
    carry, carry_b = np.zeros((0, 0)), np.zeros((0, b.shape[1]))  # the triangle left, from column c on
    done = 0  # the rows taken in
    finished = []  # (c, e, c1, R rows (e - c, c1 - c), their right-hand sides)
    for c in range(0, n, block):
        e = min(c + block, n)
        r1 = max(int(last_row[e - 1]) + 1, done)
        c1 = max(int(last_col[r1 - 1]) + 1 if r1 else e, c + carry.shape[1], e)
        stack = np.zeros((len(carry) + r1 - done, c1 - c))
        stack[: len(carry), : carry.shape[1]] = carry
        stack[len(carry) :] = a[done:r1, c:c1]
        rhs = np.concatenate([carry_b, b[done:r1]])
        done = r1
        q, r = np.linalg.qr(stack, mode="reduced")
        if len(r) < e - c:
            raise np.linalg.LinAlgError("the matrix does not have full column rank")
        qtb = q.T @ rhs
        finished.append((c, e, c1, r[: e - c], qtb[: e - c]))
        carry, carry_b = r[e - c :, e - c :], qtb[e - c :]
    x = np.zeros((n, b.shape[1]))
    for c, e, c1, r, qtb in reversed(finished):
        x[c:e] = np.linalg.solve(r[:, : e - c], qtb - r[:, e - c :] @ x[e:c1])
    return x


def _pole_errors(rebuilt: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """(n,): per pole row (rest axes, homogeneous last: (x w, ..., w)), an upper bound
    of how far the rebuilt point lies from the pole's point."""
    w = poles[..., -1]
    pts = poles[..., :-1] / w[..., None]
    d = rebuilt - poles
    err = (np.linalg.norm(d[..., :-1], axis=-1) + np.linalg.norm(pts, axis=-1) * np.abs(d[..., -1])) / np.abs(w)
    return err.reshape(len(poles), -1).max(axis=1)


def _single_removals(breaks: np.ndarray, full: np.ndarray, p: int, target: np.ndarray, tol: float) -> np.ndarray:
    """Where each knot is lowered from p to at most p - 1: a knot of multiplicity p - 1
    inserted once more adds one pole, ``J = (h_B A + h_A B) / (h_A + h_B)`` between its
    neighbours A and B (h_A, h_B the spans beside it) and changes no other, so lowering
    it only drops J, where J is that blend to ``tol``. Returns the targets (m - 1,)
    with p where it is not; the poles are ``full`` without the dropped rows."""
    h = np.diff(breaks)
    j = np.nonzero(target == p - 1)[0]
    if not len(j):
        return target
    at = (j + 1) * p  # the pole of each such break
    ha, hb = h[j], h[j + 1]
    shape = (-1,) + (1,) * (full.ndim - 1)
    blend = (hb.reshape(shape) * full[at - 1] + ha.reshape(shape) * full[at + 1]) / (ha + hb).reshape(shape)
    out = target.copy()
    out[j[_pole_errors(blend, full[at]) > tol]] = p
    return out


def smooth_bspline(
    breaks: np.ndarray, coefficients: np.ndarray, continuity: np.ndarray | None, rel: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bézier pieces -> (knots, poles, multiplicities) of one B-spline whose interior
    knot j has multiplicity ``degree - continuity[j]`` (at least 1), where it holds:
    lowered by one, the knot's pole is dropped (:func:`_single_removals`); lowered by
    more, the poles solve knot insertion back to the pieces in least squares, and
    where a rebuilt pole lies farther than ``rel`` of the largest coordinate from the
    piece's, the breaks around it keep the multiplicity of the degree and the rest are
    solved again.

    breaks : (m + 1,); coefficients : (m, p + 1, *rest), homogeneous along the last
    axis (weight last); continuity : (m - 1,) int or None (0)
    Returns knots (n + p + 1,), poles (n, *rest), multiplicities (m + 1,) int.
    """
    knots, full = from_pieces(breaks, coefficients)
    p = int(coefficients.shape[1]) - 1
    breaks = np.asarray(breaks, dtype=float)
    inner = len(breaks) - 2
    cont = np.zeros(inner, dtype=np.int64) if continuity is None else np.asarray(continuity, dtype=np.int64)
    target = np.clip(p - cont, 1, p)
    pts = full[..., :-1] / full[..., -1:]
    tol = rel * max(float(np.abs(pts).max()), 1e-300)
    if np.all(target >= p - 1):
        target = _single_removals(breaks, full, p, target, tol)
        mult = np.concatenate([[p + 1], target, [p + 1]])
        keep = np.ones(len(full), dtype=bool)
        keep[(np.nonzero(target == p - 1)[0] + 1) * p] = False
        return np.repeat(breaks, mult), full[keep], mult
    flat = full.reshape(len(full), -1)
    while True:
        mult = np.concatenate([[p + 1], target, [p + 1]])
        if np.all(target == p):
            return knots, full, mult
        reduced = np.repeat(breaks, mult)
        extra = [float(x) for x, r in zip(breaks[1:-1], target) for _ in range(p - int(r))]
        t = _insertion_matrix(reduced, p, sorted(extra))
        poles = banded_lstsq(t, flat)
        err = _pole_errors((t @ poles).reshape(full.shape), full)
        bad = np.nonzero(err > tol)[0]
        if not len(bad):
            return reduced, poles.reshape((len(poles),) + full.shape[1:]), mult
        junction = np.arange(1, inner + 1) * p  # the pole index of each interior break
        near = np.abs(bad[:, None] - junction[None, :]).min(axis=0) < p + 1
        if not np.any(near & (target < p)):
            target[:] = p
        target[near] = p


def closed_ends(poles: np.ndarray, axis: int, rel: float) -> np.ndarray:
    """The poles with the last row along ``axis`` made the first, bitwise, where the two
    lie within ``rel`` of the largest coordinate (points and weights; a surface closed
    round on itself: Open CASCADE's ``IsUClosed`` asks for equal weights to the last
    bit, and the composition's rounding and the knot removal leave some 1e-15).

    poles : (..., 4) homogeneous, weight last -> the same shape
    """
    first = np.take(poles, 0, axis=axis)
    last = np.take(poles, -1, axis=axis)
    pts = poles[..., :-1] / poles[..., -1:]
    tol = rel * max(float(np.abs(pts).max()), 1e-300)
    if _pole_errors(last[None], first[None]).max() > tol:
        return poles
    out = np.array(poles)
    index = [slice(None)] * out.ndim
    index[axis] = -1
    out[tuple(index)] = first
    return out


def evaluate_bspline(knots: np.ndarray, degree: int, poles: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A B-spline at parameters, de Boor's algorithm (for the tests and checks).

    knots : (n + degree + 1,); poles : (n, *rest); x : (m,) -> (m, *rest)
    """
    knots = np.asarray(knots, dtype=float)
    poles = np.asarray(poles, dtype=float)
    x = np.asarray(x, dtype=float)
    n, p = len(poles), degree
    k = np.clip(np.searchsorted(knots, x, side="right") - 1, p, n - 1)
    d = np.stack([poles[k - p + j] for j in range(p + 1)], axis=1)  # (m, p + 1, *rest)
    shape = (-1,) + (1,) * (poles.ndim - 1)
    for r in range(1, p + 1):
        for j in range(p, r - 1, -1):
            left = knots[k - p + j]
            right = knots[k + 1 + j - r]
            alpha = ((x - left) / (right - left)).reshape(shape)
            d[:, j] = (1.0 - alpha) * d[:, j - 1] + alpha * d[:, j]
    return d[:, p]
