"""A deformed face's parameters arranged for Open CASCADE's default integration
(docs/design.md, "CAD parts", "Open CASCADE facts").

``BRepGProp``'s default integration takes one Gauss rule over u, from the face's
u-minimum to each point of its edges' rules: where the surface has a u-knot inside
the face, that rule runs across it, where the integrand is only C1 (the arcs'
junctions, a B-spline's breakpoints), and converges slowly. A face whose knots are all
in one parameter is written with that parameter as v (:func:`transposed`): the new u
is the old v, the new v the old u negated (``T(a, b) = S(-b, a)``), so ``T_a x T_b =
S_u x S_v``: the same normal, the face's orientation kept, its pcurves mapped by the
same quarter turn (:func:`transposed_uv`), which needs no face's range: the check
makes the same (u, v) of a point on a piece of a split face as on a whole one.

Owns: which faces are knotted and which are transposed, and the map. Layer ``cad``: numpy only.
"""

from __future__ import annotations

import numpy as np

from .conics import RationalSurface

#: A break this close to a face's bound (relative to the range) is not inside it.
INSIDE_REL = 1e-9


def inner_breaks(breaks: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The breaks strictly inside [lo, hi] (by :data:`INSIDE_REL` of its length)."""
    eps = INSIDE_REL * (hi - lo)
    b = np.asarray(breaks, dtype=float)[1:-1]
    return b[(b > lo + eps) & (b < hi - eps)]


def knotted(surface: RationalSurface, bounds: np.ndarray) -> tuple[bool, bool]:
    """Whether the face over ``bounds`` ((u0, u1, v0, v1) in the surface's parameters)
    has breaks inside it in u, and in v. Both: no transposition leaves its inner rule
    smooth (a whole torus; ``occ_impl.knot_split`` splits such faces first)."""
    u0, u1, v0, v1 = (float(x) for x in bounds)
    return len(inner_breaks(surface.ubreaks, u0, u1)) > 0, len(inner_breaks(surface.vbreaks, v0, v1)) > 0


def transposes(surface: RationalSurface, bounds: np.ndarray) -> bool:
    """Whether the face over ``bounds`` has breaks inside it in u and none in v
    (:func:`knotted`): it is then written transposed."""
    in_u, in_v = knotted(surface, bounds)
    return in_u and not in_v


def transposed(surface: RationalSurface) -> RationalSurface:
    """The surface with (u, v) -> (v, -u): patches and coefficients swapped, the new v
    (the old u) reversed, continuities and angular flags following."""
    c = surface.coefficients.transpose(1, 0, 3, 2, 4)[:, ::-1, :, ::-1]
    ucont, vcont = surface.ucontinuity, surface.vcontinuity
    return RationalSurface(
        ubreaks=np.array(surface.vbreaks, dtype=float),
        vbreaks=-np.asarray(surface.ubreaks, dtype=float)[::-1],
        coefficients=np.ascontiguousarray(c),
        angular=(surface.angular[1], surface.angular[0]),
        one_span=(surface.one_span[1], surface.one_span[0]),
        ucontinuity=None if vcont is None else np.array(vcont),
        vcontinuity=None if ucont is None else np.array(ucont)[::-1].copy(),
    )


def transposed_uv(uv: np.ndarray) -> np.ndarray:
    """(n, 2) parameters of a surface -> those of its :func:`transposed`."""
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    return np.stack([uv[:, 1], -uv[:, 0]], -1)
