"""Trimming curves (pcurves) in the parameters of a deformed face (docs/design.md,
"CAD parts").

A face whose surface is a plane or a B-spline keeps its (u, v): its pcurves stay as
they are. On a cylinder, cone, sphere or torus an angle u becomes the rational
parameter ``t = angle_to_param(u)`` (:mod:`.conics`), and a circle or ellipse edge
gets the rational parameter of its own angle; each pcurve follows:

- a coordinate that is constant stays constant (its angle mapped): exact;
- a line pcurve ``u = c + d s`` (d = +-1) in an angle of the face, on a conic edge in
  its rational parameter ``sigma``: on each interval where the edge's piece and the
  face's piece are fixed, ``tan((s - mu_j)/2)`` is a Möbius function of sigma (the
  piece's factor lambda), and ``t`` one of it (``tan(d theta + B) = (d T cos B + sin
  B) / (cos B - d T sin B)``, then the face piece's inverse map), so the pcurve is a
  rational curve of degree 1 (:func:`mobius_line`): exact;
- a circle or ellipse pcurve of a conic edge on a face that keeps its parameters is
  the conic in the edge's rational parameter (:func:`.conics.ellipse` over the same
  range, the same pieces): exact;
- anything else (a B-spline pcurve in an angle, a B-spline pcurve of a circle edge)
  is fitted: Bézier pieces of degree :data:`FIT_DEGREE` interpolating the exact map at
  Chebyshev-Lobatto nodes, pieces halved until the error at the points between the
  nodes is below the tolerance (:func:`fit`).

Owns: the pcurve rules (kept, mapped, Möbius, fitted). Layer ``cad``: may import base,
``geometry``, ``io``, ``mesh``, ``core`` and ``cad`` (numpy only, no Open CASCADE).
"""

from __future__ import annotations

import numpy as np

from ..errors import GeometryError
from ..tolerances import BREAK_MERGE_REL
from . import conics
from .bernstein import binomials, evaluate
from .conics import RationalCurve, angle_to_param, param_to_angle

#: The degree of a fitted pcurve's pieces: Chebyshev interpolation of a smooth map
#: converges like (h / 2)^(d + 1), and the Bernstein collocation matrix at d + 1
#: Chebyshev-Lobatto nodes stays well conditioned at this degree.
FIT_DEGREE = 7
#: A fitted pcurve has at most this many pieces before the fit gives up.
FIT_MAX_PIECES = 4096


def _piece(x: float, breaks: np.ndarray) -> int:
    return int(np.clip(np.searchsorted(breaks, x, side="right") - 1, 0, len(breaks) - 2))


def _arc_matrices(breaks: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Piece i of an angle chain (:mod:`.conics`) as two 2x2 matrices on homogeneous
    columns (x, 1): the parameter t -> tan((phi - m_i) / 2), and its inverse."""
    a0, a1 = float(breaks[i]), float(breaks[i + 1])
    lam = float(conics.arc_mobius(breaks)[i])
    tb = np.tan(0.25 * (a1 - a0))
    local = np.array([[1.0, -a0], [0.0, a1 - a0]])  # t -> tau (scaled)
    sym = np.array([[lam, 0.0], [lam - 1.0, 1.0]])  # tau -> the symmetric arc's tau
    tangent = np.array([[2.0 * tb, -tb], [0.0, 1.0]])  # symmetric tau -> tan
    forward = tangent @ sym @ local
    return forward, np.linalg.inv(forward)


def mobius_line(
    edge_breaks: np.ndarray,
    face_breaks: np.ndarray,
    c: float,
    d: float,
    other: float,
    axis: int,
) -> RationalCurve:
    """The exact pcurve, in the face's rational parameter, of a line pcurve whose
    coordinate ``axis`` is the angle ``c + d s`` (d = +-1) of the face and the other
    coordinate the constant ``other`` (already in the face's parameter), on a conic
    edge whose rational parameter sigma runs over ``edge_breaks`` (angles s there).

    On an interval where the edge's piece j and the face's piece i are fixed, sigma ->
    tan((s - mu_j) / 2) -> tan((c + d s - m_i) / 2) -> t are Möbius maps (the
    middle one ``tan(d theta + B) = (d T cos B + sin B) / (cos B - d T sin B)``), so
    their product is one, a rational piece of degree 1.

    Returns a 2-D rational curve of degree 1 (homogeneous (m, 2, 3)) on
    [edge_breaks[0], edge_breaks[-1]], its breaks the edge's and the sigma where the
    angle crosses a break of the face.
    """
    if abs(abs(d) - 1.0) > 1e-12:
        raise GeometryError("a Möbius pcurve needs a unit slope in the angle")
    d = float(np.sign(d))
    s0, s1 = float(edge_breaks[0]), float(edge_breaks[-1])
    # the sigma where c + d s crosses a face break
    cross_s = (np.asarray(face_breaks, dtype=float) - c) / d
    cross_s = cross_s[(cross_s > s0) & (cross_s < s1)]
    cross = angle_to_param(cross_s, edge_breaks)
    near = np.abs(cross[:, None] - np.asarray(edge_breaks)[None, :]).min(axis=1) if len(cross) else cross
    sig = np.unique(np.concatenate([edge_breaks, cross[near > BREAK_MERGE_REL * (s1 - s0)]]))
    pieces = np.empty((len(sig) - 1, 2, 3))
    for k in range(len(sig) - 1):
        lo, hi = float(sig[k]), float(sig[k + 1])
        mid = 0.5 * (lo + hi)
        j = _piece(mid, edge_breaks)
        i = _piece(c + d * float(param_to_angle(np.array([mid]), edge_breaks)[0]), face_breaks)
        edge, _ = _arc_matrices(edge_breaks, j)
        _, face = _arc_matrices(face_breaks, i)
        mu = 0.5 * float(edge_breaks[j] + edge_breaks[j + 1])
        m = 0.5 * float(face_breaks[i] + face_breaks[i + 1])
        b = 0.5 * (c + d * mu - m)
        turn = np.array([[d * np.cos(b), np.sin(b)], [-d * np.sin(b), np.cos(b)]])
        total = face @ turn @ edge @ np.array([[hi - lo, lo], [0.0, 1.0]])  # local rho -> t
        ends = total @ np.array([[0.0, 1.0], [1.0, 1.0]])  # columns: (t w, w) at rho = 0, 1
        ends = ends / ends[1, 0] if k == 0 else ends * (pieces[k - 1, 1, 2] / ends[1, 0])
        for r in range(2):
            row = [0.0, 0.0, float(ends[1, r])]
            row[axis] = float(ends[0, r])
            row[1 - axis] = other * float(ends[1, r])
            pieces[k, r] = row
    if not np.all(pieces[..., 2] > 0):
        raise GeometryError("a Möbius pcurve with a pole inside its range")
    # each piece is scaled to start with the weight the one before ends with: they share
    # their end coefficients, one rational B-spline of degree 1
    return RationalCurve(breaks=sig, coefficients=pieces)


def lobatto_nodes(n: int) -> np.ndarray:
    """(n + 1,) Chebyshev-Lobatto nodes on [0, 1], ends included, increasing."""
    return 0.5 * (1.0 - np.cos(np.pi * np.arange(n + 1) / n))


def bernstein_matrix(x: np.ndarray, n: int) -> np.ndarray:
    """(len(x), n + 1): B_i^n(x)."""
    i = np.arange(n + 1)
    return binomials(n) * x[:, None] ** i * (1.0 - x[:, None]) ** (n - i)


def fit(
    exact,
    lo: float,
    hi: float,
    tol: np.ndarray,
    breaks: np.ndarray | None = None,
    degree: int = FIT_DEGREE,
) -> tuple[RationalCurve, float]:
    """A polynomial pcurve within ``tol`` of a map, piece by piece.

    exact : callable, (n,) float parameters -> (n, 2) float points
    tol : (2,) float, the largest error allowed per coordinate
    breaks : parameters where the map may be less smooth (cut there first)
    Returns (the curve, non-rational pieces of ``degree`` on [lo, hi] (homogeneous,
    weights 1); the largest error found relative to ``tol``, at most 1).
    """
    tol = np.asarray(tol, dtype=float)
    cuts = [lo, hi] if breaks is None else sorted({lo, hi, *[float(b) for b in breaks if lo < b < hi]})
    todo = [(a, b) for a, b in zip(cuts[:-1], cuts[1:])][::-1]
    nodes = lobatto_nodes(degree)
    inv = np.linalg.inv(bernstein_matrix(nodes, degree))
    probe = 0.5 * (nodes[:-1] + nodes[1:])
    done: list[tuple[float, float, np.ndarray]] = []
    worst = 0.0
    while todo:
        a, b = todo.pop()
        if len(done) + len(todo) >= FIT_MAX_PIECES:
            raise GeometryError(f"a pcurve could not be fitted to {tol.max():.3g} in {FIT_MAX_PIECES} pieces")
        coeff = inv @ exact(a + (b - a) * nodes)
        err = np.abs(evaluate(coeff, probe, 1) - exact(a + (b - a) * probe)) / tol
        e = float(err.max())
        if e <= 1.0:
            done.append((a, b, coeff))
            worst = max(worst, e)
        else:
            m = 0.5 * (a + b)
            todo += [(m, b), (a, m)]
    done.sort(key=lambda r: r[0])
    brk = np.array([done[0][0]] + [r[1] for r in done])
    coeffs = np.stack([np.concatenate([c, np.ones((len(c), 1))], -1) for _, _, c in done])
    # the pieces interpolate the map at their ends: neighbours meet to rounding
    return RationalCurve(breaks=brk, coefficients=coeffs), worst
