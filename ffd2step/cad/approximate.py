"""Faces and edges whose exact images are above Open CASCADE's degree, fitted to a
tolerance the user gives (docs/design.md, "CAD parts").

The exact image is composed first (:mod:`.compose`, any degree in numpy) and then
fitted over the same parameters, so the face's pcurves stay what they are for the
exact image: each Bézier piece of the image is interpolated by a polynomial of
:data:`APPROX_DEGREE` per parameter at Chebyshev-Lobatto nodes (tensor product for a
surface), and the pieces are halved, every piece of a row or column together (a
surface's pieces are a grid), until the fit is within the tolerance at the nodes'
midpoints and the pieces' edges. The result is a polynomial B-spline (weights 1) of
that degree, its knots the pieces' breaks.

Owns: :func:`fit_surface`, :func:`fit_curve`. Layer ``cad``: imports base and numpy.
"""

from __future__ import annotations

import numpy as np

from ..errors import GeometryError
from .conics import RationalCurve, RationalSurface
from .pcurves import bernstein_matrix, fit, lobatto_nodes

#: A face or edge is fitted to this share of the tolerance asked for: the fit is
#: checked at points between its nodes, and a point elsewhere may be a little
#: farther off; the file is then held to the whole tolerance.
APPROX_FIT_SHARE = 0.5
#: The degree per parameter of a fitted face or edge.
APPROX_DEGREE = 7
#: A fitted face has at most this many pieces per parameter (each halving gains about
#: 2^8 in accuracy on a smooth image, so a reasonable tolerance needs few).
APPROX_MAX_PIECES = 64


def _probe(nodes: np.ndarray) -> np.ndarray:
    """Where a fit is checked on [0, 1]: between the nodes and at both ends."""
    return np.concatenate([[0.0], 0.5 * (nodes[:-1] + nodes[1:]), [1.0]])


def _halved(breaks: np.ndarray, bad: np.ndarray) -> np.ndarray:
    """``breaks`` (m + 1,) with the intervals where ``bad`` (m,) bool halved."""
    mids = 0.5 * (breaks[:-1] + breaks[1:])[bad]
    return np.sort(np.concatenate([breaks, mids]))


def fit_surface(image: RationalSurface, tol: float) -> tuple[RationalSurface, float]:
    """A polynomial surface within ``tol`` (a length) of ``image`` over its own
    parameters: (the surface, :data:`APPROX_DEGREE` per parameter, weights 1; the
    largest error found at the check points)."""
    nodes = lobatto_nodes(APPROX_DEGREE)
    inv = np.linalg.inv(bernstein_matrix(nodes, APPROX_DEGREE))
    probe = _probe(nodes)
    at_probe = bernstein_matrix(probe, APPROX_DEGREE)
    ub, vb = np.asarray(image.ubreaks, dtype=float), np.asarray(image.vbreaks, dtype=float)
    while True:
        if len(ub) > APPROX_MAX_PIECES + 1 or len(vb) > APPROX_MAX_PIECES + 1:
            raise GeometryError(
                f"a face could not be fitted to {tol:.3g} in {APPROX_MAX_PIECES} pieces per parameter: "
                "give a larger tolerance"
            )
        values = _image_grid(image, ub, vb, nodes)  # (mu, mv, n, n, 3)
        coeffs = np.einsum("ia,jb,uvabk->uvijk", inv, inv, values)
        fitted = np.einsum("ai,bj,uvijk->uvabk", at_probe, at_probe, coeffs)
        err = np.linalg.norm(fitted - _image_grid(image, ub, vb, probe), axis=-1).max(axis=(2, 3))
        bad = err > tol
        if not bad.any():
            break
        ub, vb = _halved(ub, bad.any(axis=1)), _halved(vb, bad.any(axis=0))
    hom = np.concatenate([coeffs, np.ones(coeffs.shape[:-1] + (1,))], -1)
    fitted = RationalSurface(ubreaks=ub, vbreaks=vb, coefficients=hom, angular=image.angular, one_span=image.one_span)
    return fitted, float(err.max())


def _local(breaks: np.ndarray, parent: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For the pieces between ``breaks`` (m + 1,), each inside one piece of ``parent``:
    (the parent piece of each (m,) int, the parameters ``at`` (k,) of [0, 1] on each
    piece in its parent's [0, 1] (m, k))."""
    mid = 0.5 * (breaks[:-1] + breaks[1:])
    owner = np.clip(np.searchsorted(parent, mid, side="right") - 1, 0, len(parent) - 2)
    lo, width = parent[owner], np.diff(parent)[owner]
    points = breaks[:-1, None] + np.diff(breaks)[:, None] * at
    return owner, (points - lo[:, None]) / width[:, None]


def _image_grid(image: RationalSurface, ub: np.ndarray, vb: np.ndarray, at: np.ndarray) -> np.ndarray:
    """(mu, mv, k, k, 3): ``image`` at the tensor grid ``at`` (k,) of every piece of
    ``ub`` x ``vb`` (each inside one of the image's patches), by Bernstein matrices."""
    p, q = image.degrees
    iu, lu = _local(ub, np.asarray(image.ubreaks, dtype=float), at)
    iv, lv = _local(vb, np.asarray(image.vbreaks, dtype=float), at)
    bu = np.stack([bernstein_matrix(x, p) for x in lu])  # (mu, k, p + 1)
    bv = np.stack([bernstein_matrix(x, q) for x in lv])  # (mv, k, q + 1)
    out = np.empty((len(iu), len(iv), len(at), len(at), 3))
    for i in range(len(iu)):
        rows = np.einsum("ap,vpqk->vaqk", bu[i], image.coefficients[iu[i]][iv])  # (mv, k, q + 1, 4)
        hom = np.einsum("vbq,vaqk->vabk", bv, rows)
        out[i] = hom[..., :3] / hom[..., 3:]
    return out


def fit_curve(image: RationalCurve, tol: float) -> tuple[RationalCurve, float]:
    """A polynomial curve within ``tol`` (a length, per coordinate over sqrt(3)) of
    ``image`` over its own parameter, cut first at its pieces' breaks: (the curve of
    :data:`APPROX_DEGREE`, weights 1; the largest error found, a length)."""
    per = np.full(image.coefficients.shape[-1] - 1, tol / np.sqrt(image.coefficients.shape[-1] - 1))
    breaks = np.asarray(image.breaks, dtype=float)
    curve, worst = fit(image.evaluate, float(breaks[0]), float(breaks[-1]), per, breaks, APPROX_DEGREE)
    curve = RationalCurve(
        breaks=curve.breaks, coefficients=curve.coefficients, angular=image.angular, one_span=image.one_span
    )
    return curve, worst * float(per[0]) * np.sqrt(len(per))
