"""A knot box's polynomial composed with a rational Bézier curve or surface, exactly
(docs/design.md, "CAD parts").

Inside one knot box the lattice is ``R(X) = sum P_abc B_a^ku(X) B_b^kv(Y) B_c^kw(Z)``
in the box's own coordinates ``X = (x_local - t_s) / (t_{s+1} - t_s)``, an affine
function of the world point (through the lattice's frame), with the box's Bézier net
``P_abc`` (the lattice's control points after knot insertion, :func:`box_nets`). A
rational patch in homogeneous form ``H = (x w, y w, z w, w)`` has box coordinates
``X_a = N_a / D_a``, polynomials, so ``B_i^k(X_a) = C(k, i) N_a^i (D_a - N_a)^(k-i) /
D_a^k`` and::

    R(S) = [sum P_abc T_1a T_2b T_3c] / prod D_a^(k_a),   T_ai = C(k_a, i) N_a^i (D_a - N_a)^(k_a - i)

a rational patch in the input's own parameters, every product exact in the
Bernstein basis (:mod:`.bernstein`). With ``N_a = Q_a = (H @ A)_a`` and ``D_a = w``
the degree is ``n p`` per parameter of degree p (n = ku + kv + kw). Smaller where a
box coordinate does not depend on a parameter (the paper's Table 1, extended to
rational patches): when the weight is a product ``w(u) w'(v)`` (every analytic
surface, every non-rational one) and ``X_a`` does not vary along u, ``N_a`` and
``D_a`` drop to degree 0 in u (the weight's u factor cancels), and axis a adds
nothing to the degree in u. :func:`analyse` finds these forms and the degree before
any product is formed (:func:`predicted_degrees`); Open CASCADE's limit is
:data:`OCC_MAX_DEGREE`.

Owns: :class:`BoxMap`, the composition of a knot box's polynomial with rational patches,
the degrees it makes (:class:`DegreeError` above :data:`OCC_MAX_DEGREE`). Layer ``cad``:
may import base, ``geometry``, ``io``, ``mesh``, ``core`` and ``cad`` (numpy only, no
Open CASCADE).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import DegreeError, GeometryError
from ..geometry.lattice import Lattice
from ..tolerances import DEPENDENCE_REL
from . import bernstein as bz
from .conics import RationalCurve, RationalSurface
from .extraction import bezier_pieces

#: The largest degree of an Open CASCADE B-spline or Bézier curve or surface
#: (``Geom_BSplineSurface::MaxDegree()``, 25).
OCC_MAX_DEGREE = 25


@dataclass(frozen=True, kw_only=True)
class BoxMap:
    """One knot box of a lattice as a Bézier volume in its own coordinates.

    span : (3,) int
        The knot-span indices of the box (:meth:`Lattice.find_spans`).
    degree : (3,) int
    net : (ku + 1, kv + 1, kw + 1, 3) float
        The box's Bézier control points (world).
    affine : (4, 3) float
        Homogeneous world points (x w, y w, z w, w) @ affine = homogeneous box
        coordinates (X w, Y w, Z w).
    """

    span: tuple[int, int, int]
    degree: tuple[int, int, int]
    net: np.ndarray
    affine: np.ndarray

    @property
    def total_degree(self) -> int:
        return int(sum(self.degree))

    def to_box(self, points: np.ndarray) -> np.ndarray:
        """World points (m, 3) -> box coordinates (m, 3)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        return points @ self.affine[:3] + self.affine[3]

    def evaluate(self, points: np.ndarray) -> np.ndarray:
        """The box's polynomial at world points (m, 3) -> (m, 3), de Casteljau in the net."""
        return bz.evaluate(self.net, self.to_box(points), 3)


def box_nets(lattice: Lattice) -> np.ndarray:
    """(m0, m1, m2, ku + 1, kv + 1, kw + 1, 3): the Bézier net of every knot box,
    box (i, j, k) being the i-th interval between the breakpoints of axis 0, and so on
    (Bézier extraction of the lattice along each axis)."""
    c = np.asarray(lattice.control_points, dtype=float)  # (nu, nv, nw, 3)
    c = bezier_pieces(lattice.knots[0], lattice.degree[0], c, axis=0).coefficients  # (m0, k0+1, nv, nw, 3)
    c = bezier_pieces(lattice.knots[1], lattice.degree[1], c, axis=2).coefficients  # (m1, k1+1, m0, k0+1, nw, 3)
    c = bezier_pieces(lattice.knots[2], lattice.degree[2], c, axis=4).coefficients  # (m2, k2+1, m1, k1+1, m0, k0+1, 3)
    return np.ascontiguousarray(c.transpose(4, 2, 0, 5, 3, 1, 6))


def box_map(lattice: Lattice, span, nets: np.ndarray | None = None) -> BoxMap:
    """The :class:`BoxMap` of the knot box with span indices ``span`` (3,)."""
    span = tuple(int(s) for s in span)
    nets = box_nets(lattice) if nets is None else nets
    index = []
    h, lo = np.empty(3), np.empty(3)
    for a in range(3):
        t = lattice.knots[a]
        b = lattice.breakpoints(a)
        index.append(int(np.searchsorted(b, t[span[a]], side="right")) - 1)
        lo[a], h[a] = t[span[a]], t[span[a] + 1] - t[span[a]]
    frame = lattice.frame
    origin = frame.to_local(np.zeros(3))
    linear = frame.to_local(np.eye(3)) - origin  # row i: the local image of world axis i
    affine = np.vstack([linear / h, (origin - lo) / h])
    return BoxMap(
        span=span,  # type: ignore[arg-type]
        degree=lattice.degree,
        net=np.array(nets[tuple(index)]),
        affine=affine,
    )


@dataclass(frozen=True, kw_only=True)
class AxisForms:
    """The box coordinates of one patch as ratios of polynomials (see the module
    docstring), found before any product is formed.

    numerators, denominators : three polynomials each, (X_a = N_a / D_a), at their
        own degree per parameter (0 along a parameter X_a does not depend on)
    degrees : (nvar,) int, the composed patch's degree per parameter
    """

    numerators: tuple[np.ndarray, np.ndarray, np.ndarray]
    denominators: tuple[np.ndarray, np.ndarray, np.ndarray]
    degrees: tuple[int, ...]


def degree_bound(patch_degrees, lattice_degree) -> tuple[int, ...]:
    """The generic degree of a composed patch: n p per parameter, n = ku + kv + kw."""
    n = int(sum(lattice_degree))
    return tuple(n * int(p) for p in patch_degrees)


def _constant_along(c: np.ndarray, axis: int, scale: float) -> bool:
    ref = np.take(c, [0], axis=axis)
    return bool(np.all(np.abs(c - ref) <= DEPENDENCE_REL * scale))


def _weight_factors(w: np.ndarray, nvar: int) -> list[np.ndarray] | None:
    """[w_u, (w_v)] with w = w_u (x) w_v to :data:`DEPENDENCE_REL`, each reduced to
    degree 0 where constant; None when the weight does not factor."""
    scale = float(np.abs(w).max())
    if nvar == 1:
        factors = [w]
    else:
        wu, wv = w[:, 0], w[0, :] / w[0, 0]
        if np.abs(np.multiply.outer(wu, wv) - w).max() > DEPENDENCE_REL * scale:
            return None
        factors = [wu, wv]
    out = []
    for f in factors:
        fscale = float(np.abs(f).max())
        out.append(np.array([f.mean()]) if np.all(np.abs(f - f[0]) <= DEPENDENCE_REL * fscale) else f)
    return out


def _outer(factors: list[np.ndarray]) -> np.ndarray:
    out = factors[0]
    for f in factors[1:]:
        out = np.multiply.outer(out, f)
    return out


def analyse(hpatch: np.ndarray, box: BoxMap, nvar: int) -> AxisForms:
    """The box coordinates of a rational Bézier patch as ratios N_a / D_a of
    polynomials of the lowest degrees this finds, and the composed degree.

    hpatch : (p + 1, [q + 1,] 4) float, homogeneous (x w, y w, z w, w)
    """
    hpatch = np.asarray(hpatch, dtype=float)
    if hpatch.ndim != nvar + 1 or hpatch.shape[-1] != 4:
        raise GeometryError(f"a homogeneous patch of {nvar} parameters needs shape (..., 4), got {hpatch.shape}")
    w = hpatch[..., 3]
    if not np.all(w > 0):
        raise GeometryError("a rational patch needs positive weights")
    q = hpatch @ box.affine  # (..., 3) homogeneous box coordinates
    # the size of the terms each Q_a sums: rounding is relative to it
    qscale = (np.abs(hpatch) @ np.abs(box.affine)).reshape(-1, 3).max(axis=0)
    factors = _weight_factors(w, nvar)
    nums, dens = [], []
    for a in range(3):
        qa = q[..., a]
        if factors is None:  # a weight that does not factor: no reduction
            nums.append(qa)
            dens.append(w)
            continue
        num = qa
        den_factors = []
        for d in range(nvar):
            f = factors[d]
            shape = [1] * nvar
            shape[d] = len(f)
            ratio = num / f.reshape(shape) if len(f) > 1 else num / f[0]
            scale = float(qscale[a]) / float(np.abs(f).min())
            if _constant_along(ratio, d, scale):
                num = ratio.mean(axis=d, keepdims=True)
                den_factors.append(np.ones(1))
            else:
                den_factors.append(f)
        nums.append(num)
        dens.append(_outer(den_factors))
    degrees = []
    for d in range(nvar):
        total = 0
        for a in range(3):
            total += box.degree[a] * max(nums[a].shape[d] - 1, dens[a].shape[d] - 1)
        degrees.append(total)
    return AxisForms(numerators=tuple(nums), denominators=tuple(dens), degrees=tuple(degrees))  # type: ignore[arg-type]


def predicted_degrees(hpatch: np.ndarray, box: BoxMap, nvar: int) -> tuple[int, ...]:
    """The degree per parameter :func:`compose` will give, found without composing."""
    return analyse(hpatch, box, nvar).degrees


def check_degrees(degrees, what: str) -> None:
    """A :class:`DegreeError` naming ``what`` where a degree exceeds :data:`OCC_MAX_DEGREE`."""
    if max(degrees) > OCC_MAX_DEGREE:
        shown = " x ".join(str(d) for d in degrees)
        raise DegreeError(f"{what}: its image would have degree {shown}, above Open CASCADE's {OCC_MAX_DEGREE}")


def _bernstein_terms(num: np.ndarray, den: np.ndarray, k: int, nvar: int) -> np.ndarray:
    """(*degrees, k + 1): T_i = C(k, i) N^i (D - N)^(k - i), the homogeneous Bernstein
    basis of degree k at X = N / D, all at one degree."""
    rest = bz.add(den, num, nvar, sign=-1.0)
    target = tuple(max(x, y) for x, y in zip(bz.degrees(num, nvar), bz.degrees(den, nvar)))
    num = bz.elevate(num, target, nvar)
    pn = bz.power(num, k, nvar)
    pr = bz.power(rest, k, nvar)
    binom = bz.binomials(k)
    terms = [binom[i] * bz.product(pn[i], pr[k - i], nvar) for i in range(k + 1)]
    return np.stack(terms, axis=-1)


def compose(hpatch: np.ndarray, box: BoxMap, nvar: int, forms: AxisForms | None = None) -> np.ndarray:
    """R composed with a rational Bézier patch, exactly: the homogeneous coefficients
    of the image, in the patch's own parameters, of degree :func:`predicted_degrees`.

    hpatch : (p + 1, [q + 1,] 4) float -> (P + 1, [Q + 1,] 4) float
    """
    forms = analyse(hpatch, box, nvar) if forms is None else forms
    t1, t2, t3 = (_bernstein_terms(forms.numerators[a], forms.denominators[a], box.degree[a], nvar) for a in range(3))
    v = np.einsum("...c,abcx->...abx", t3, box.net)  # (*d3, ku + 1, kv + 1, 3)
    u = bz.product(t2[..., None, :, None], v, nvar).sum(axis=-2)  # (*d23, ku + 1, 3)
    num = bz.product(t1[..., :, None], u, nvar).sum(axis=-2)  # (*d, 3)
    weight = np.ones((1,) * nvar)
    for a in range(3):
        weight = bz.product(weight, bz.power(forms.denominators[a], box.degree[a], nvar)[-1], nvar)
    target = tuple(max(x, y) for x, y in zip(bz.degrees(num, nvar), bz.degrees(weight, nvar)))
    num = bz.elevate(num, target, nvar)
    weight = bz.elevate(weight, target, nvar)
    return np.concatenate([num * 1.0, weight[..., None]], axis=-1)


def compose_many(forms: list[AxisForms], boxes: list[BoxMap], nvar: int) -> list[np.ndarray]:
    """:func:`compose` of many patches, given their :func:`analyse` forms and boxes:
    the patches of one box whose forms have the same shapes go through it together,
    stacked on an axis after the polynomial ones (the Bernstein products broadcast
    over it), so a part of many faces costs a few products per kind of patch, not a
    few per patch. Each patch's coefficients are the ones :func:`compose` gives it
    alone (the same operations on each element).

    forms, boxes : one per patch -> one (P + 1, [Q + 1,] 4) float array per patch
    """
    out: list[np.ndarray | None] = [None] * len(forms)
    groups: dict[tuple, list[int]] = {}
    for k, (f, box) in enumerate(zip(forms, boxes, strict=True)):
        key = (box.span, *(np.shape(x) for x in (*f.numerators, *f.denominators)))
        groups.setdefault(key, []).append(k)
    for members in groups.values():
        first = forms[members[0]]
        stacked = AxisForms(
            numerators=tuple(np.stack([forms[k].numerators[a] for k in members], axis=-1) for a in range(3)),
            denominators=tuple(np.stack([forms[k].denominators[a] for k in members], axis=-1) for a in range(3)),
            degrees=first.degrees,
        )
        images = compose(None, boxes[members[0]], nvar, stacked)  # (*degrees, batch, 4)
        for b, k in enumerate(members):
            out[k] = images[..., b, :]
    return out  # type: ignore[return-value]


def patch_forms(item: RationalSurface | RationalCurve, box: BoxMap) -> list[AxisForms]:
    """:func:`analyse` of each Bézier patch (piece) of a surface (curve) in ``box``, in
    the order of its coefficients: what its degree is found from and it is composed
    with (found once, used for both)."""
    c = item.coefficients
    nvar = (c.ndim - 1) // 2  # (mu, mv, p + 1, q + 1, 4) or (m, p + 1, 4)
    return [analyse(patch, box, nvar) for patch in c.reshape((-1, *c.shape[nvar:]))]


def forms_degrees(forms: list[AxisForms]) -> tuple[int, ...]:
    """The composed degree per parameter of an item whose patches have ``forms``: the
    largest over them (all patches are written at one degree)."""
    return tuple(int(max(f.degrees[k] for f in forms)) for k in range(len(forms[0].degrees)))


def surface_degrees(surface: RationalSurface, box: BoxMap) -> tuple[int, int]:
    """The degree of :func:`compose_surface`'s result, found without composing: the
    largest over the patches of :func:`predicted_degrees`."""
    return forms_degrees(patch_forms(surface, box))  # type: ignore[return-value]


def compose_surface(
    surface: RationalSurface, box: BoxMap, what: str = "a surface", limited: bool = True
) -> RationalSurface:
    """The image of a surface under one knot box's polynomial, patch by patch, all
    patches at one degree (:func:`surface_degrees`, checked against
    :data:`OCC_MAX_DEGREE` before any product is formed unless not ``limited``: an
    image to be fitted, :mod:`.approximate`): same breaks, same parameters
    (``angular`` kept)."""
    return compose_surfaces([surface], [box], [what], [limited])[0]


def compose_surfaces(
    surfaces: list[RationalSurface],
    boxes: list[BoxMap],
    whats: list[str],
    limited: list[bool],
    forms: list[list[AxisForms]] | None = None,
) -> list[RationalSurface]:
    """:func:`compose_surface` of many surfaces, each in its box, their patches
    composed together (:func:`compose_many`); every degree checked before any
    product is formed. ``forms``: each surface's :func:`patch_forms`, where already
    found."""
    degrees, images = _composed(surfaces, boxes, whats, limited, forms)
    out = []
    for surface, (p, q) in zip(surfaces, degrees, strict=True):
        mu, mv = surface.coefficients.shape[:2]
        coefficients = np.empty((mu, mv, p + 1, q + 1, 4))
        for i in range(mu):
            for j in range(mv):
                coefficients[i, j] = bz.elevate(next(images), (p, q), 2)
        out.append(
            RationalSurface(
                ubreaks=surface.ubreaks,
                vbreaks=surface.vbreaks,
                coefficients=_matched_scales(coefficients),
                angular=surface.angular,
                one_span=surface.one_span,
                ucontinuity=surface.ucontinuity,
                vcontinuity=surface.vcontinuity,
            )
        )
    return out


def _composed(items: list, boxes: list[BoxMap], whats: list[str], limited: list[bool], forms: list | None):
    """(each item's degrees, checked against :data:`OCC_MAX_DEGREE` where limited;
    an iterator over all their patches composed, item by item, in each one's order):
    the part :func:`compose_surfaces` and :func:`compose_curves` share."""
    forms = [patch_forms(item, box) for item, box in zip(items, boxes, strict=True)] if forms is None else forms
    degrees, patch_boxes = [], []
    for own, box, what, limit in zip(forms, boxes, whats, limited, strict=True):
        degrees.append(forms_degrees(own))
        if limit:
            check_degrees(degrees[-1], what)
        patch_boxes += [box] * len(own)
    return degrees, iter(
        compose_many([f for own in forms for f in own], patch_boxes, len(degrees[0]) if degrees else 1)
    )


def _ratio(a: np.ndarray, b: np.ndarray) -> float | None:
    """The constant c with b = c a (homogeneous coefficients along the last axis, the
    weight last), None where the weights are not in one ratio to rounding."""
    r = b[..., -1] / a[..., -1]
    c = float(np.median(r))
    return c if np.all(np.abs(r - c) <= 1e-12 * abs(c)) else None


def _matched_scales(out: np.ndarray) -> np.ndarray:
    """Composed patches (mu, mv, P + 1, Q + 1, 4), each scaled by a constant so that it
    meets its neighbours with the same homogeneous coefficients, not only the same
    points: :func:`analyse` divides each patch's box coordinates by its own weight
    factors, which differ between patches by a constant (the weight of the other
    parameter where a patch starts), and its power scales the composed patch. Scaling
    a rational patch does not change it; the junctions then keep the homogeneous
    continuity of the input. Patches are matched along u in the first row of
    patches, then along v; a pair not in one ratio is left as it is."""
    out = out.copy()
    mu, mv = out.shape[:2]
    for i in range(1, mu):
        c = _ratio(out[i - 1, 0, -1, :], out[i, 0, 0, :])
        if c is not None:
            out[i] /= c
    for j in range(1, mv):
        for i in range(mu):
            c = _ratio(out[i, j - 1, :, -1], out[i, j, :, 0])
            if c is not None:
                out[i, j] /= c
    return out


def curve_degree(curve: RationalCurve, box: BoxMap) -> int:
    """The degree of :func:`compose_curve`'s result, found without composing."""
    return forms_degrees(patch_forms(curve, box))[0]


def compose_curve(curve: RationalCurve, box: BoxMap, what: str = "a curve", limited: bool = True) -> RationalCurve:
    """The image of a 3-D curve under one knot box's polynomial, as :func:`compose_surface`."""
    return compose_curves([curve], [box], [what], [limited])[0]


def compose_curves(
    curves: list[RationalCurve],
    boxes: list[BoxMap],
    whats: list[str],
    limited: list[bool],
    forms: list[list[AxisForms]] | None = None,
) -> list[RationalCurve]:
    """:func:`compose_curve` of many curves, as :func:`compose_surfaces`."""
    for curve in curves:
        if curve.coefficients.shape[-1] != 4:
            raise GeometryError("only a 3-D curve has an image under the lattice")
    degrees, images = _composed(curves, boxes, whats, limited, forms)
    result = []
    for curve, (degree,) in zip(curves, degrees, strict=True):
        out = np.stack([bz.elevate(next(images), (degree,), 1) for _ in curve.coefficients])
        for i in range(1, len(out)):  # as _matched_scales
            c = _ratio(out[i - 1, -1], out[i, 0])
            if c is not None:
                out[i] /= c
        result.append(replace(curve, coefficients=out))
    return result


def lipschitz_bound(lattice: Lattice) -> float:
    """An upper bound of |R(x) - R(y)| / |x - y| over the lattice's box (world to
    world): each partial derivative (local) is a B-spline volume bounded by its
    control points (convex hull), the local coordinates are the world's through the
    frame, at most 1 / ``Frame.min_scale`` longer, and |J| <= |J|_F."""
    cols = [float(np.linalg.norm(d.control_points, axis=-1).max()) for d in lattice._derivatives]
    return float(np.sqrt(sum(c * c for c in cols))) / lattice.frame.min_scale
