"""Frames and bidegrees of coplanar groups (paper Sect. 3.3.3, Table 1; docs/design.md, Skew frames).

A group's plane is parameterized affinely, ``p(σ, τ) = origin + σ a + τ b``. Its
image under a knot box's polynomial has degree ``Σ k_m`` over the axes ``m`` where
``a`` has a non-zero component in σ, and likewise for ``b`` in τ (docs/design.md,
The method).

- ``frames="paper"``: Table 1 exactly, an orthonormal (s, t) per normal pattern.
- ``frames="skew"`` (default, docs/design.md, Skew frames): ``a = n × e_i``, ``b = n × e_j`` with
  ``i ≠ j``, giving ``(K - k_i) × (K - k_j)`` for a general plane, ``K = Σ k``.
  ``a`` and ``b`` are independent iff ``n_l ≠ 0`` (l the third axis); among the
  admissible pairs (``|n_l| ≥ SKEW_LIMIT``) the one with fewest control points
  wins, then the largest ``|n_l|``.

Either way ``a × b`` points along the outward normal, so outer loops run
counter-clockwise in (σ, τ). ``to_param`` maps a point of the plane back
to (σ, τ): for skew frames it reads σ off coordinate j and τ off coordinate i
alone, so knot planes of those axes are exactly iso-parameter lines.

Owns: :class:`Frames`, :func:`make_frames` (stage 3). Layer
``core``: may import base, ``geometry``, ``io``, ``mesh`` and the core stages that run
before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol
from ..settings import FrameKind


@dataclass
class Frames:
    """Per group: a, b : (g, 3) float; to_param : (g, 2, 3) float; bidegree : (g, 2) int."""

    a: np.ndarray
    b: np.ndarray
    to_param: np.ndarray
    bidegree: np.ndarray


def clean_normals(normals: np.ndarray) -> np.ndarray:
    """Unit normals with components below UNIT_ZERO set to exactly zero. (g, 3) -> (g, 3)"""
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    n = np.where(np.abs(n) < tol.UNIT_ZERO, 0.0, n)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def degree_of_direction(vectors: np.ndarray, degree: np.ndarray) -> np.ndarray:
    """Σ k_m over the non-zero components m. (g, 3) -> (g,) int"""
    return ((vectors != 0) * np.asarray(degree)).sum(axis=1)


def _cross_axis(n: np.ndarray, i: int) -> np.ndarray:
    """n × e_i, exactly (a permutation of n's components with signs). (g, 3) -> (g, 3)"""
    e = np.zeros(3)
    e[i] = 1.0
    out = np.cross(n, e)
    return np.where(out == 0, 0.0, out)  # no negative zeros


def skew_frames(normals: np.ndarray, degree, crossings: np.ndarray | None = None) -> Frames:
    """docs/design.md, Skew frames. normals : (g, 3) unit, cleaned; degree : (3,) int.

    crossings : (g, 3) int, optional: how many knot planes of each axis cross each
    plane's region. Given, ties in control points go to the frame whose axes read off
    σ (region mode: the oblique one, depending on both σ and τ, and the σ-only one; the
    region mode cuts the region by their planes) have the fewest crossings.
    """
    degree = np.asarray(degree)
    g = len(normals)
    pairs = [(i, j) for i in range(3) for j in range(3) if i != j]
    cost = np.empty((g, len(pairs)))
    cands = []
    for c, (i, j) in enumerate(pairs):
        l = 3 - i - j
        a, b = _cross_axis(normals, i), _cross_axis(normals, j)
        # a × b = n (n · (e_i × e_j)); flip b where that points inward
        sign = np.sign(normals[:, l] * np.cross(np.eye(3)[i], np.eye(3)[j])[l])
        b = b * np.where(sign < 0, -1.0, 1.0)[:, None]
        da, db = degree_of_direction(a, degree), degree_of_direction(b, degree)
        nl = np.abs(normals[:, l])
        ok = nl >= tol.SKEW_LIMIT
        # fewest control points first, then fewest planes cutting the region (those of
        # the axes read off σ: the oblique one and the σ-only one, see core.deform),
        # then the best conditioned (largest |n_l| <= 1)
        cross = np.where(a != 0, crossings, 0).sum(axis=1) if crossings is not None else 0
        cost[:, c] = np.where(ok, ((da + 1) * (db + 1)) * 1e9 + cross - 0.5 * nl, np.inf)
        cands.append((i, j, a, b, da, db))
    best = np.argmin(cost, axis=1)
    a = np.empty((g, 3))
    b = np.empty((g, 3))
    bideg = np.empty((g, 2), dtype=np.int64)
    to_param = np.zeros((g, 2, 3))
    for c, (i, j, ca, cb, da, db) in enumerate(cands):
        m = best == c
        if not np.any(m):
            continue
        a[m], b[m] = ca[m], cb[m]
        bideg[m, 0], bideg[m, 1] = da[m], db[m]
        # b_j = 0 and a_i = 0: σ from coordinate j, τ from coordinate i
        to_param[m, 0, j] = 1.0 / ca[m, j]
        to_param[m, 1, i] = 1.0 / cb[m, i]
    return Frames(a, b, to_param, bideg)


def paper_frames(normals: np.ndarray, degree) -> Frames:
    """Table 1 of the paper. normals : (g, 3) unit, cleaned; degree : (3,) int."""
    degree = np.asarray(degree)
    n = normals
    g = len(n)
    s = np.zeros((g, 3))
    t = np.zeros((g, 3))
    zero = n == 0
    nz = zero.sum(axis=1)
    nx_, ny_, nz_ = n[:, 0], n[:, 1], n[:, 2]
    # rows 1-3: axis-parallel planes
    for axis, s_vec, t_axis in ((0, (0, 1, 0), 2), (1, (0, 0, 1), 0), (2, (1, 0, 0), 1)):
        m = (nz == 2) & ~zero[:, axis]
        s[m] = s_vec
        t[m, t_axis] = np.sign(n[m, axis])
    # rows 4-6: one zero component
    m = (nz == 1) & zero[:, 0]
    s[m], t[m] = (1, 0, 0), np.stack([0 * nx_, nz_, -ny_], axis=1)[m]
    m = (nz == 1) & zero[:, 1]
    s[m], t[m] = (0, 1, 0), np.stack([nz_, 0 * nx_, -nx_], axis=1)[m]
    m = (nz == 1) & zero[:, 2]
    s[m], t[m] = (0, 0, 1), np.stack([ny_, -nx_, 0 * nx_], axis=1)[m]
    # row 7: general, s free of the largest-degree axis
    m = nz == 0
    ku, kv, kw = degree
    if ku >= kv and ku >= kw:
        sv = np.stack([0 * nx_, -nz_, ny_], axis=1)
    elif kv >= ku and kv >= kw:
        sv = np.stack([nz_, 0 * nx_, -nx_], axis=1)
    else:
        sv = np.stack([-ny_, nx_, 0 * nx_], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):  # rows of other cases
        sv = sv / np.linalg.norm(sv, axis=1, keepdims=True)
    s[m] = sv[m]
    t[m] = np.cross(n[m], s[m])
    # Table 1's row (n_x, 0, n_z) gives s × t = -n: turn t so that s × t = n (outer loops counter-clockwise)
    flip = np.einsum("ij,ij->i", np.cross(s, t), n) < 0
    t[flip] *= -1.0
    s = np.where(s == 0, 0.0, s)
    t = np.where(t == 0, 0.0, t)
    bideg = np.stack([degree_of_direction(s, degree), degree_of_direction(t, degree)], axis=1)
    return Frames(s, t, np.stack([s, t], axis=1), bideg)


def make_frames(
    normals: np.ndarray,
    degree,
    kind: FrameKind | str = FrameKind.SKEW,
    crossings: np.ndarray | None = None,
    flat: np.ndarray | None = None,
) -> Frames:
    """Frames for unit normals (g, 3) of groups in a lattice of the given degree
    (``crossings``: see :func:`skew_frames`). ``flat`` (g,) bool: the groups whose
    image is their own plane (the lattice is the identity there): bidegree (1, 1)."""
    kind = FrameKind(kind)
    n = clean_normals(normals)
    out = skew_frames(n, degree, crossings) if kind is FrameKind.SKEW else paper_frames(n, degree)
    if flat is not None and np.any(flat):
        out.bidegree[flat] = 1
    return out
