"""One-dimensional B-spline mathematics, shared by the lattice (a trivariate
tensor product, :mod:`.lattice`) and the surfaces and curves across knot planes
(:mod:`.spline_images`): clamped knots, Greville abscissae, span lookup, the basis
functions, collocation and the derivative. Free functions on arrays, Piegl and
Tiller's algorithms ("The NURBS Book", A2.1, A2.2, Eq. 3.8) vectorized.

Owns: one-dimensional B-spline knots, spans, basis and collocation. Layer ``geometry``:
may import the base modules (errors, tolerances, settings, sizes, facts) and
``geometry``.
"""

from __future__ import annotations

import numpy as np


def clamped_uniform_knots(lo: float, hi: float, count: int, degree: int) -> np.ndarray:
    """(count + degree + 1,) float: k+1 copies of lo, lo + j h (j = 1..n-k-1), k+1
    copies of hi, with h = (hi - lo) / (n - k)."""
    h = (hi - lo) / (count - degree)
    interior = lo + h * np.arange(1, count - degree)
    return np.concatenate([np.full(degree + 1, lo), interior, np.full(degree + 1, hi)])


def greville(knots: np.ndarray, degree: int) -> np.ndarray:
    """Greville abscissae g_i = mean(t[i+1 .. i+k]) (the span midpoints for degree 0),
    of one knot vector or of rows of them: (m,) -> (n,), (g, m) -> (g, n), n = m - k - 1.
    Control points at these reproduce linear functions."""
    knots = np.asarray(knots, dtype=float)
    n = knots.shape[-1] - degree - 1
    if degree == 0:
        return 0.5 * (knots[..., :-1] + knots[..., 1:])
    idx = np.arange(n)[:, None] + 1 + np.arange(degree)
    return knots[..., idx].mean(axis=-1)


def find_spans(knots: np.ndarray, degree: int, x: np.ndarray) -> np.ndarray:
    """The knot span i (t_i <= x < t_{i+1}, the last span closed) of each parameter
    (Piegl-Tiller A2.1): knots (m,), x (s,) -> (s,) int; or per row, knots (g, m),
    x (g, s) -> (g, s) int. Repeated knots give the non-empty span."""
    knots, x = np.asarray(knots, dtype=float), np.asarray(x, dtype=float)
    n = knots.shape[-1] - degree - 1
    if knots.ndim == 1:
        span = np.searchsorted(knots, x, side="right") - 1
    else:
        span = np.sum(knots[:, None, :] <= x[:, :, None], axis=2) - 1
    return np.clip(span, degree, n - 1)


def basis_functions(knots: np.ndarray, degree: int, span: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The degree+1 non-zero B-spline basis functions of ``span`` at ``x`` (Cox-de Boor).

    The Piegl-Tiller algorithm A2.2, vectorized over points. With ``x`` outside
    the span it evaluates that span's polynomial pieces there (generalized de
    Boor-Cox, paper Sect. 3.4.2).

    knots : (m,) float; span : (n,) int; x : (n,) float  ->  (n, degree+1) float
    """
    n = len(x)
    basis = np.zeros((n, degree + 1))
    basis[:, 0] = 1.0
    left = np.zeros((n, degree + 1))
    right = np.zeros((n, degree + 1))
    for j in range(1, degree + 1):
        left[:, j] = x - knots[span + 1 - j]
        right[:, j] = knots[span + j] - x
        saved = np.zeros(n)
        for r in range(j):
            temp = basis[:, r] / (right[:, r + 1] + left[:, j - r])
            basis[:, r] = saved + right[:, r + 1] * temp
            saved = left[:, j - r] * temp
        basis[:, j] = saved
    return basis


def collocation(knots: np.ndarray, degree: int, x: np.ndarray) -> np.ndarray:
    """B-spline collocation matrices: knots (g, m), x (g, s) -> (g, s, m - degree - 1),
    ``A[g, r, c] = N_c(x[g, r])``."""
    g, m = knots.shape
    n = m - degree - 1
    span = find_spans(knots, degree, x)
    flat_span = (span + m * np.arange(g)[:, None]).ravel()
    basis = basis_functions(knots.ravel(), degree, flat_span, x.ravel()).reshape(g, x.shape[1], degree + 1)
    out = np.zeros((g, x.shape[1], n))
    cols = span[..., None] - degree + np.arange(degree + 1)
    np.put_along_axis(out, cols, basis, axis=2)
    return out


def derivative(poles: np.ndarray, knots: np.ndarray, degree: int, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The derivative along one parameter as a B-spline of one degree less
    (Piegl-Tiller Eq. 3.8): ``Q_i = k (P_{i+1} - P_i) / (t_{i+k+1} - t_{i+1})``, 0
    where that knot interval is empty.

    poles : (n, ...) along ``axis``; knots : (n + degree + 1,). Returns (poles', knots').
    """
    p = np.moveaxis(poles, axis, 0)
    denom = (knots[degree + 1 : degree + len(p)] - knots[1 : len(p)]).reshape((-1,) + (1,) * (p.ndim - 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(denom > 0, degree * (p[1:] - p[:-1]) / np.where(denom > 0, denom, 1), 0.0)
    return np.moveaxis(q, 0, axis), knots[1:-1]
