"""Polynomials in the Bernstein basis, of one or two variables on [0, 1] (docs/design.md,
"CAD parts").

A polynomial of degree (p, q) is the array ``c`` of its Bernstein coefficients, the
polynomial axes first: ``c[i, j, ...] `` multiplies ``B_i^p(u) B_j^q(v)``; trailing
axes are components (three coordinates and a weight for a rational surface in
homogeneous form, ``(x w, y w, z w, w)``) or a batch, and broadcast in products and
sums. ``nvar`` (1 for a curve, 2 for a surface) says how many leading axes are
polynomial ones.

Products are exact in this basis (Farin, "Curves and Surfaces for CAGD", Sect. 5.4;
Piegl and Tiller, "The NURBS Book", Sect. 5.6's product formula):
``B_i^p B_k^r = C(p, i) C(r, k) / C(p + r, i + k) B_{i+k}^{p+r}``, so scaling each
coefficient by its binomials, convolving and dividing by the product's binomials
multiplies two polynomials; only positive factors enter, so the rounding stays of
the order of the coefficients' magnitudes times the degree.

Owns: Bernstein polynomials, their products and evaluation. Layer ``cad``: may import
base, ``geometry``, ``io``, ``mesh``, ``core`` and ``cad`` (numpy only, no Open
CASCADE).
"""

from __future__ import annotations

from functools import cache

import numpy as np


@cache
def binomials(n: int) -> np.ndarray:
    """(n + 1,) float: C(n, 0) .. C(n, n), exact for n up to 1029 (below 2^53 up to 56)."""
    row = [1.0]
    for k in range(n):
        row.append(row[-1] * (n - k) / (k + 1))
    out = np.round(np.array(row))
    out.setflags(write=False)
    return out


def degrees(c: np.ndarray, nvar: int) -> tuple[int, ...]:
    """The degree of ``c`` in each of its ``nvar`` variables."""
    return tuple(int(n) - 1 for n in np.shape(c)[:nvar])


@cache
def _scale(shape: tuple[int, ...], ndim: int) -> np.ndarray:
    """The outer product of binomial rows for a coefficient array of ``shape`` (its
    polynomial axes), shaped to broadcast against an array of ``ndim`` axes (read-only,
    cached: a composition asks for a few shapes thousands of times)."""
    out = np.ones(())
    for n in shape:
        out = np.multiply.outer(out, binomials(n - 1))
    out = out.reshape(out.shape + (1,) * (ndim - len(shape)))
    out.setflags(write=False)
    return out


def product(a: np.ndarray, b: np.ndarray, nvar: int) -> np.ndarray:
    """The product of two polynomials of ``nvar`` variables, degrees adding.

    a : (p + 1, [q + 1,] *ra); b : (r + 1, [s + 1,] *rb) -> (p + r + 1, [q + s + 1,] *broadcast(ra, rb))
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    da, db = a.shape[:nvar], b.shape[:nvar]
    if np.prod(da) > np.prod(db):  # loop over the smaller factor
        a, b, da, db = b, a, db, da
    rest = np.broadcast_shapes(a.shape[nvar:], b.shape[nvar:])
    sa = a * _scale(da, a.ndim)
    sb = b * _scale(db, b.ndim)
    out_shape = tuple(x + y - 1 for x, y in zip(da, db))
    out = np.zeros(out_shape + rest)
    for idx in np.ndindex(*da):
        window = tuple(slice(i, i + n) for i, n in zip(idx, db))
        out[window] += sa[idx] * sb
    return out / _scale(out_shape, out.ndim)


def power(a: np.ndarray, k: int, nvar: int) -> list[np.ndarray]:
    """[a^0, a^1, .., a^k]: the powers of a polynomial (a^0 = 1 of degree 0, shaped
    like one coefficient of ``a``)."""
    a = np.asarray(a, dtype=float)
    out = [np.ones((1,) * nvar + a.shape[nvar:])]
    for _ in range(k):
        out.append(product(out[-1], a, nvar))
    return out


def elevate(c: np.ndarray, target: tuple[int, ...], nvar: int) -> np.ndarray:
    """The same polynomial of degree ``target`` (each at least its degree): repeated
    degree elevation, ``c'_i = i/(p+1) c_{i-1} + (1 - i/(p+1)) c_i`` per step
    (Farin Sect. 6.1), one variable at a time."""
    c = np.asarray(c, dtype=float)
    for axis in range(nvar):
        p, t = c.shape[axis] - 1, int(target[axis])
        if t < p:
            raise ValueError(f"cannot elevate degree {p} to {t}")
        c = np.moveaxis(c, axis, 0)
        for d in range(p, t):
            alpha = (np.arange(d + 2) / (d + 1)).reshape((-1,) + (1,) * (c.ndim - 1))
            padded = np.concatenate([np.zeros((1,) + c.shape[1:]), c, np.zeros((1,) + c.shape[1:])])
            c = alpha * padded[:-1] + (1 - alpha) * padded[1:]
        c = np.moveaxis(c, 0, axis)
    return c


def add(a: np.ndarray, b: np.ndarray, nvar: int, sign: float = 1.0) -> np.ndarray:
    """``a + sign b``, both elevated to their common degree first."""
    target = tuple(max(x, y) for x, y in zip(degrees(a, nvar), degrees(b, nvar)))
    return elevate(a, target, nvar) + sign * elevate(b, target, nvar)


def evaluate(c: np.ndarray, params: np.ndarray, nvar: int) -> np.ndarray:
    """The polynomial at points by de Casteljau's algorithm (stable at any degree).

    c : (p + 1, [q + 1,] *rest); params : (m, nvar) float (or (m,) for one variable)
    -> (m, *rest)
    """
    c = np.asarray(c, dtype=float)
    params = np.asarray(params, dtype=float).reshape(-1, nvar)
    rest = c.shape[nvar:]
    # first variable: the coefficients of each point's remaining polynomial
    cur = np.broadcast_to(c, (len(params),) + c.shape)
    for axis in range(nvar):
        t = params[:, axis].reshape((-1,) + (1,) * (cur.ndim - 1))
        n = cur.shape[1]
        work = cur
        for _ in range(n - 1):
            work = (1 - t) * work[:, :-1] + t * work[:, 1:]
        cur = work[:, 0]
    return cur.reshape((len(params),) + rest)


def subdivide(c: np.ndarray, t: float, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The two pieces of ``c`` on [0, t] and [t, 1] along ``axis``, each reparametrized
    to [0, 1] (de Casteljau's triangle)."""
    c = np.moveaxis(np.asarray(c, dtype=float), axis, 0)
    left, right = [c[0]], [c[-1]]
    work = c
    for _ in range(len(c) - 1):
        work = (1 - t) * work[:-1] + t * work[1:]
        left.append(work[0])
        right.append(work[-1])
    lo = np.moveaxis(np.stack(left), 0, axis)
    hi = np.moveaxis(np.stack(right[::-1]), 0, axis)
    return lo, hi


def rational_points(h: np.ndarray) -> np.ndarray:
    """Homogeneous (..., d + 1) -> affine (..., d): the last component divides."""
    h = np.asarray(h, dtype=float)
    return h[..., :-1] / h[..., -1:]
