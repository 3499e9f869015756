"""Trimming curves (pcurves) in the parameters of a deformed face (docs/design.md,
"CAD parts").

A face whose surface is a plane or a B-spline keeps its (u, v): its pcurves stay as
they are. On a cylinder, cone, sphere or torus an angle u becomes the rational
parameter ``t = angle_to_param(u)`` (:mod:`.conics`), and a circle or ellipse edge
gets the rational parameter of its own angle; each pcurve follows:

- a coordinate that is constant stays constant (its angle mapped): exact;
- a line pcurve ``u = c + d s`` (d = +-1) in an angle of the face, on a conic edge in
  its rational parameter ``sigma``: on each interval where the edge's piece and the
  face's piece are fixed, ``tan((s - mu_j)/2)`` is linear in sigma and ``t`` is a
  Möbius function of it (``tan(d theta + B) = (d T cos B + sin B) / (cos B - d T sin
  B)``), so the pcurve is a rational curve of degree 1 (:func:`mobius_line`): exact;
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
        e0, e1 = float(edge_breaks[j]), float(edge_breaks[j + 1])
        mu, beta = 0.5 * (e0 + e1), 0.5 * (e1 - e0)
        i = _piece(c + d * float(param_to_angle(np.array([mid]), edge_breaks)[0]), face_breaks)
        a0, a1 = float(face_breaks[i]), float(face_breaks[i + 1])
        m, alpha = 0.5 * (a0 + a1), 0.5 * (a1 - a0)
        b = 0.5 * (c + d * mu - m)
        cb, sb = np.cos(b), np.sin(b)
        for r, x in enumerate((lo, hi)):
            tt = (2.0 * (x - e0) / (e1 - e0) - 1.0) * np.tan(0.5 * beta)  # tan((s - mu) / 2)
            num = d * tt * cb + sb
            den = cb - d * tt * sb  # cos(psi) / cos(theta) > 0
            t_hom = (a0 + 0.5 * (a1 - a0)) * den + (a1 - a0) / (2.0 * np.tan(0.5 * alpha)) * num
            row = [0.0, 0.0, den]
            row[axis] = t_hom
            row[1 - axis] = other * den
            pieces[k, r] = row
    # the weight cos(psi) / cos(theta) is continuous at every break (the half angles
    # change sign there, their cosines do not), so the pieces already share their end
    # coefficients: one rational B-spline of degree 1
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


def face_map(uv: np.ndarray, breaks: tuple[np.ndarray, np.ndarray], angular: tuple[bool, bool]) -> np.ndarray:
    """A face's input (u, v) -> its deformed surface's parameters: angles through
    :func:`.conics.angle_to_param`, the rest as they are. (n, 2) -> (n, 2)."""
    out = np.array(uv, dtype=float).reshape(-1, 2)
    for k in range(2):
        if angular[k]:
            out[:, k] = angle_to_param(out[:, k], breaks[k])
    return out
