"""Bézier control points by sampling and interpolation (paper Sect. 3.4, Eq. 3 and 4).

A tensor-product Bézier surface of bidegree (p, q) is fixed by its values at the
equispaced samples ``(i/p, j/q)``. The paper solves Eq. (3) along one direction
and Eq. (4) along the other with the constant inverse matrices ``B_k^{-1}``;
both stages together are one ``einsum``, batched over every group of one bidegree.
Samples are evaluated with the *group's* knot box (generalized de Boor-Cox,
Sect. 3.4.2), since a group's bounding rectangle may stick out of its box.

Edges: the image of a segment ``(1-t) A + t B`` in one knot box is a
Bézier curve of degree ``Σ k_m`` over the axes where ``B - A`` is non-zero; its end
control points are set to the vertex images, so curves and vertices agree bit for bit.

Both run about the lattice's centres (docs/design.md, "Placement"): the samples are
taken at offsets from its :attr:`~.Lattice.local_centre`, solved as values minus
its :attr:`~.Lattice.centre`, and the centre is added to the control points once,
so that far from the origin they are off by the rounding of their own coordinates,
not by that of the samples amplified by ``B_k^{-1}``.

Owns: the Bernstein basis, Bézier interpolation of the lattice's image
(:class:`PoleSets`). Layer ``geometry``: may import the base modules (errors,
tolerances, settings, sizes, facts) and ``geometry``.
"""

from __future__ import annotations

from functools import cache
from math import comb

import numpy as np

from . import placement
from .lattice import Lattice


def bernstein_basis(degree: int, t: np.ndarray) -> np.ndarray:
    """All Bernstein polynomials of a degree at parameters: t (...) -> (..., degree+1)."""
    t = np.asarray(t, dtype=float)[..., None]
    r = np.arange(degree + 1)
    binom = np.array([comb(degree, int(j)) for j in r], dtype=float)
    return binom * t**r * (1 - t) ** (degree - r)


@cache
def bernstein_matrix(degree: int) -> np.ndarray:
    """B_k of Eq. (3): ``B[i, r] = B_r^k(i/k)``. (k+1, k+1) float."""
    return bernstein_basis(degree, np.arange(degree + 1) / max(degree, 1))


@cache
def bernstein_inverse(degree: int) -> np.ndarray:
    """B_k^{-1}, precomputed once per degree (the paper keeps k <= 12). (k+1, k+1) float."""
    inv = np.linalg.inv(bernstein_matrix(degree))
    inv.flags.writeable = False
    return inv


def interpolate_surfaces(
    lattice: Lattice,
    corner: np.ndarray,
    du: np.ndarray,
    dv: np.ndarray,
    box: np.ndarray,
    bidegree: tuple[int, int],
) -> np.ndarray:
    """Control points of the images of parallelograms of one bidegree (Eq. 3-4).

    corner : (g, 3) float, the point at (u, v) = (0, 0), as an offset from the
        lattice's :attr:`~.Lattice.local_centre`
    du, dv : (g, 3) float, the parallelogram's sides (u and v from 0 to 1)
    box : (g, 3) int, knot box of each group
    Returns (g, p+1, q+1, 3) float.
    """
    p, q = bidegree
    u = np.arange(p + 1) / max(p, 1)
    v = np.arange(q + 1) / max(q, 1)
    pts = (
        corner[:, None, None, :]
        + u[None, :, None, None] * du[:, None, None, :]
        + v[None, None, :, None] * dv[:, None, None, :]
    )
    spans = np.broadcast_to(box[:, None, None, :], pts.shape)
    samples = lattice.evaluate(
        pts.reshape(-1, 3), spans.reshape(-1, 3), about=lattice.local_centre, relative=True
    ).reshape(pts.shape)
    # B_p^-1 S B_q^-T per group (Eq. 3 then Eq. 4), as two tensor contractions
    t = np.tensordot(samples, bernstein_inverse(p), axes=([1], [1]))  # (g, b, x, i)
    t = np.tensordot(t, bernstein_inverse(q), axes=([1], [1]))  # (g, x, i, j)
    return placement.shift(np.ascontiguousarray(t.transpose(0, 2, 3, 1)), lattice.centre)


def interpolate_segments(
    lattice: Lattice,
    start: np.ndarray,
    end: np.ndarray,
    box: np.ndarray,
    degree: int,
    start_image: np.ndarray,
    end_image: np.ndarray,
) -> np.ndarray:
    """Control points of the images of segments of one degree (see the module docstring).

    start, end : (e, 3) float pre-image end points; box : (e, 3) int
    start_image, end_image : (e, 3) float, the vertex images: the end samples,
        and so exactly the end poles
    Returns (e, degree+1, 3) float.
    """
    t = np.arange(1, degree) / degree
    about, centre = lattice.local_centre, lattice.centre
    pts = placement.shift(start, -about)[:, None, :] + t[None, :, None] * (end - start)[:, None, :]
    spans = np.broadcast_to(box[:, None, :], pts.shape)
    inner = lattice.evaluate(pts.reshape(-1, 3), spans.reshape(-1, 3), about=about, relative=True).reshape(pts.shape)
    ends = [placement.shift(x, -centre)[:, None] for x in (start_image, end_image)]
    samples = np.concatenate([ends[0], inner, ends[1]], axis=1)
    poles = placement.shift(np.einsum("ia,eax->eix", bernstein_inverse(degree), samples), centre)
    poles[:, 0], poles[:, -1] = start_image, end_image
    return poles


class PoleSets:
    """Control points of many curves or surfaces of mixed degree, stored as one
    array per degree class; ``poles[i]`` is item i's (d+1, 3) or (p+1, q+1, 3) array.

    Filling per class keeps the interpolation free of per-item Python loops.
    """

    def __init__(self, count: int):
        self._class = np.full(count, -1, dtype=np.int64)
        self._slot = np.zeros(count, dtype=np.int64)
        self._arrays: list[np.ndarray] = []

    def put(self, items: np.ndarray, poles: np.ndarray) -> None:
        """Store ``poles`` (len(items), ...) for ``items`` (one degree class)."""
        self._class[items] = len(self._arrays)
        self._slot[items] = np.arange(len(items))
        self._arrays.append(poles)

    def __getitem__(self, i: int) -> np.ndarray:
        return self._arrays[self._class[i]][self._slot[i]]

    def classes(self, items: np.ndarray):
        """Split ``items`` (n,) by degree class: yields (positions in ``items``,
        their stacked poles (k, ...)), without a loop per item."""
        cls = self._class[items]
        for c in np.unique(cls).tolist():
            pos = np.nonzero(cls == c)[0]
            yield pos, self._arrays[c][self._slot[items[pos]]]

    def __len__(self) -> int:
        return len(self._class)

    def __iter__(self):
        return (self[i] for i in range(len(self)))
