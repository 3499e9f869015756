"""Conics and the elementary surfaces as rational Bézier pieces, with the exact map
between an angle and the rational parameter (docs/design.md, "CAD parts").

No rational parametrization of a circle is linear in the angle, so a cylinder,
cone, sphere or torus (whose (u, v) are angles, Open CASCADE's ``ElSLib``) cannot be
a NURBS in its own (u, v): its image is built in a parameter ``t`` that equals the
angle at the pieces' ends. An arc [a, b] is cut into m equal pieces of at most
:data:`MAX_PIECE_ANGLE` (times :data:`ARC_SLACK`). The symmetric quadratic arc on
piece i, [a_i, a_i + 2 alpha], has homogeneous coefficients ``(cos a_i, sin a_i, 1),
(cos m_i, sin m_i, cos alpha), (cos b_i, sin b_i, 1)`` (m_i its middle angle; Piegl
and Tiller Sect. 7.3), and its point at local parameter s at the angle phi with::

    tan((phi - m_i) / 2) = (2 s - 1) tan(alpha / 2)

(a Möbius map of tan of the half angle). Those pieces meet with G1 but their
homogeneous forms only C0, which Open CASCADE calls ``GeomAbs_C0``; and no chain of
rational quadratics is homogeneously C1 over a whole turn (a rational quadratic circle
is ``Q(v) = (p^2 - q^2, 2 p q, p^2 + q^2)`` of a linear ``v = (p, q)``, a C1 chain of
them one line ``v(t)``, whose direction turns by less than half a turn). So piece i is
the cubic ``l_i Q(v_i)`` (:func:`unit_circle`, :func:`arc_chain`): ``v_i`` runs from
the unit vector at half its first angle to lambda_i times the one at half its last
(a Möbius reparametrization of the symmetric arc, ``s = lambda tau / (1 + (lambda -
1) tau)`` at its own parameter tau), ``l_i`` is a positive linear factor (the same
points). With ``H = l Q(v)``, ``H' = B(v, l' v + 2 l v')`` (B the polar form of Q,
injective in its second argument), so the chain is C1 in homogeneous form where
``l' v + 2 l v'`` is continuous: its part across v gives ``lambda_i lambda_(i+1) = 1``,
its part along v ``rho_(i+1) = 6 - 4 c / lambda_i - 1 / rho_i`` for the factors'
ratios ``rho_i = l_i(1) / l_i(0)`` (c = cos alpha). Taking lambda, 1 / lambda, ... and
rho, 1 / rho, ... in turn solves both with ``lambda + 1 / lambda = (8 + 4 c^2) / (6
c)``, ``rho = 3 - 2 c lambda``: the chain repeats after two pieces, its weights within
[1, 1.47] (checked in tests/test_cad_math.py). ``t = a_i + 2 alpha tau``:
:func:`angle_to_param` and :func:`param_to_angle` are the two directions. A curve
or surface in ``t`` is the same point set as the original, exactly.

Owns: :class:`RationalCurve`, :class:`RationalSurface`; conics and elementary surfaces
in a rational parameter and its angle map. Layer ``cad``: may import base, ``geometry``,
``io``, ``mesh``, ``core`` and ``cad`` (numpy only, no Open CASCADE).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError

#: The largest angle of one arc: a quarter turn keeps the symmetric arc's middle
#: weight at cos 45 degrees or more, so no weight is small.
MAX_PIECE_ANGLE = 0.5 * np.pi

#: How far past :data:`MAX_PIECE_ANGLE` an arc may run: a face's angle range is
#: padded by 1% of itself on each side (``occ_impl.cad``), and a padded quarter
#: (a fillet's) stays one arc, one Bézier span without an interior knot, which Open
#: CASCADE's default integration needs (docs/design.md, "CAD parts").
ARC_SLACK = 1.025


#: The largest angle of :func:`one_span_circle`: its smallest weight, ``c (2 - c)``
#: with c the cosine of a quarter of the angle, stays at cos 45 degrees or more, as
#: an arc's does (about 251 degrees; a whole turn would need a weight of 0).
ONE_SPAN_MAX_ANGLE = 4.0 * float(np.arccos(1.0 - np.sqrt(1.0 - np.cos(0.25 * np.pi))))


#: Whether arcs are the C1 cubic chain (the default) or symmetric quadratics, C0 at
#: their joins but one degree lower per angle (:func:`quadratic_arcs`).
_SMOOTH_ARCS: ContextVar[bool] = ContextVar("smooth_arcs", default=True)


@contextmanager
def quadratic_arcs() -> Iterator[None]:
    """Within it, every arc is the symmetric quadratic (its Möbius factor 1): images
    one degree lower per angle parameter than the C1 chain's, joined only C0 (a part
    whose C1 images would be above Open CASCADE's degree; ``occ_impl.cad.deform_part``)."""
    token = _SMOOTH_ARCS.set(False)
    try:
        yield
    finally:
        _SMOOTH_ARCS.reset(token)


def smooth_arcs() -> bool:
    """Whether arcs are the C1 chain here (not within :func:`quadratic_arcs`)."""
    return _SMOOTH_ARCS.get()


def arc_breaks(a: float, b: float) -> np.ndarray:
    """(m + 1,) float: [a, b] cut into the fewest equal pieces of at most
    :data:`MAX_PIECE_ANGLE` times :data:`ARC_SLACK`."""
    if not b > a:
        raise GeometryError(f"an arc needs an increasing angle range, got [{a}, {b}]")
    m = max(1, int(np.ceil((b - a) / (MAX_PIECE_ANGLE * ARC_SLACK) - 1e-12)))
    out = a + (b - a) * np.arange(m + 1) / m
    out[-1] = b
    return out


def arc_chain(m: int, half: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The chain of m equal cubic arcs of half angle ``half``, homogeneously C1 at every
    junction (see the module docstring): the Möbius factors (m,), lambda and 1 / lambda
    in turn; the linear factors (m, 2), (l_i(0), l_i(1)); the weights where the pieces
    meet (m + 1,), 1 and rho lambda^2 in turn, each ``l_(i+1)(0) = l_i(1) lambda_i^2``.
    One piece is the symmetric arc (lambda = 1, l = 1)."""
    if m == 1:
        return np.ones(1), np.ones((1, 2)), np.ones(2)
    c = float(np.cos(half))
    s = (8.0 + 4.0 * c * c) / (6.0 * c)
    lam = 0.5 * (s + np.sqrt(s * s - 4.0))
    rho = 3.0 - 2.0 * c * lam
    even = np.arange(m) % 2 == 0
    lams = np.where(even, lam, 1.0 / lam)
    ratios = np.where(even, rho, 1.0 / rho)
    # the weights where the pieces meet: 1, rho lambda^2, 1, ... (exactly 1 again after
    # every second piece, as rho lambda^2 / (rho lambda^2) is)
    starts = np.where(np.arange(m + 1) % 2 == 0, 1.0, rho * lam * lam)
    lf = np.stack([starts[:-1], starts[:-1] * ratios], axis=-1)
    return lams, lf, starts


def arc_mobius(breaks: np.ndarray) -> np.ndarray:
    """(m,): the Möbius factor of each piece of :func:`unit_circle`'s chain over
    ``breaks`` (m + 1,)."""
    if not smooth_arcs():
        return np.ones(len(breaks) - 1)
    return arc_chain(len(breaks) - 1, 0.5 * float(breaks[1] - breaks[0]))[0]


def unit_circle(breaks: np.ndarray) -> np.ndarray:
    """(m, 4, 3): the homogeneous cubic coefficients (cos w, sin w, w) of the unit
    circle's pieces between consecutive angles of ``breaks`` (equal pieces), the chain
    of :func:`arc_chain`: piece i is ``l_i Q(v_i)``, v_i running from the unit vector
    at half its first angle to lambda_i times that at half its last. One arc, or any
    within :func:`quadratic_arcs`: (m, 3, 3), the symmetric quadratics."""
    a, b = breaks[:-1], breaks[1:]
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    c = np.cos(half)
    if len(a) == 1 or not smooth_arcs():
        out = np.empty((len(a), 3, 3))
        out[:, 0] = np.stack([np.cos(a), np.sin(a), np.ones_like(a)], axis=-1)
        out[:, 1] = np.stack([np.cos(mid), np.sin(mid), c], axis=-1)
        out[:, 2] = np.stack([np.cos(b), np.sin(b), np.ones_like(b)], axis=-1)
        return out
    lam, lf, starts = arc_chain(len(a), 0.5 * float(breaks[1] - breaks[0]))
    lw = lam[:, None]
    quad = np.empty((len(a), 3, 3))
    quad[:, 0] = np.stack([np.cos(a), np.sin(a), np.ones_like(a)], axis=-1)
    quad[:, 1] = lw * np.stack([np.cos(mid), np.sin(mid), c], axis=-1)
    quad[:, 2] = lw**2 * np.stack([np.cos(b), np.sin(b), np.ones_like(b)], axis=-1)
    lo, hi = lf[:, :1], lf[:, 1:]  # (m, 1)
    out = np.empty((len(a), 4, 3))
    out[:, 0] = lo * quad[:, 0]
    out[:, 1] = (2.0 * lo * quad[:, 1] + hi * quad[:, 0]) / 3.0
    out[:, 2] = (lo * quad[:, 2] + 2.0 * hi * quad[:, 1]) / 3.0
    # hi lambda^2 is the next piece's start: that, exactly, so that the pieces meet
    out[:, 3] = starts[1:, None] * np.stack([np.cos(b), np.sin(b), np.ones_like(b)], axis=-1)
    return out


def arc_continuity(breaks: np.ndarray) -> np.ndarray:
    """(m - 1,) int: the homogeneous continuity of :func:`unit_circle`'s chain at its
    interior breaks, 1 at each (0 within :func:`quadratic_arcs`)."""
    return np.full(len(breaks) - 2, 1 if smooth_arcs() else 0, dtype=np.int64)


def _piece_of(x: np.ndarray, breaks: np.ndarray) -> np.ndarray:
    """The piece each value falls in (the end pieces continue beyond the ends)."""
    return np.clip(np.searchsorted(breaks, x, side="right") - 1, 0, len(breaks) - 2)


def angle_to_param(phi: np.ndarray, breaks: np.ndarray) -> np.ndarray:
    """The rational parameter t of angles (see the module docstring): (n,) -> (n,).
    Angles between breaks[0] - pi and breaks[-1] + pi have one."""
    phi = np.asarray(phi, dtype=float)
    i = _piece_of(phi, breaks)
    a, b = breaks[i], breaks[i + 1]
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    lam = arc_mobius(breaks)[i]
    sym = 0.5 + np.tan(0.5 * (phi - mid)) / (2.0 * np.tan(0.5 * half))
    tau = sym / (lam - (lam - 1.0) * sym)
    return a + (b - a) * tau


def param_to_angle(t: np.ndarray, breaks: np.ndarray) -> np.ndarray:
    """The angle of rational parameters t: (n,) -> (n,), the inverse of :func:`angle_to_param`."""
    t = np.asarray(t, dtype=float)
    i = _piece_of(t, breaks)
    a, b = breaks[i], breaks[i + 1]
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    lam = arc_mobius(breaks)[i]
    tau = (t - a) / (b - a)
    sym = lam * tau / (1.0 + (lam - 1.0) * tau)
    return mid + 2.0 * np.arctan((2.0 * sym - 1.0) * np.tan(0.5 * half))


def one_span_circle(a: float, b: float) -> np.ndarray:
    """(1, 5, 3): the homogeneous coefficients (cos w, sin w, w) of the unit circle
    from the angle a to b (less than a whole turn) as one quartic span, no interior
    break. ``Q(v) = (p^2 - q^2, 2 p q, p^2 + q^2)`` of a quadratic ``v = (p, q)``
    whose direction turns from a / 2 to b / 2 (see the module docstring: a linear v
    turns by less than half a turn, a quadratic one by up to a whole half turn):
    v's Bézier points are the unit vectors at a / 2 and b / 2 and ``(2 - c)`` times
    the one at their middle (c = cos((b - a) / 4)), which puts v's middle on the unit
    circle. Its Bernstein weights are 1, ``c (2 - c)``, ..., so less than a whole turn
    (:data:`ONE_SPAN_MAX_ANGLE`)."""
    from .bernstein import product

    theta = b - a
    if not 0.0 < theta < 2.0 * np.pi * (1.0 - 1e-9):
        raise GeometryError(f"one span covers less than a whole turn, got [{a}, {b}]")
    c = np.cos(0.25 * theta)
    half = np.array([0.5 * a, 0.25 * (a + b), 0.5 * b])
    scale = np.array([1.0, 2.0 - c, 1.0])
    p, q = scale * np.cos(half), scale * np.sin(half)  # v's quadratic Bernstein coefficients
    pp, qq, pq = product(p, p, 1), product(q, q, 1), product(p, q, 1)
    return np.stack([pp - qq, 2.0 * pq, pp + qq], axis=-1)[None]


def one_span_angle(t: np.ndarray, a: float, b: float) -> np.ndarray:
    """The angle at parameters t of :func:`one_span_circle` over [a, b], t equal to the
    angle at both ends: (n,) -> (n,). In v's frame turned to its middle, with ``u = 2
    tau - 1`` (tau the span's own parameter), ``v = (1 - (1 - c) u^2, s u)``, c and s
    the cosine and sine of a quarter of b - a."""
    t = np.asarray(t, dtype=float)
    quarter = 0.25 * (b - a)
    u = 2.0 * (t - a) / (b - a) - 1.0
    gamma = np.arctan2(np.sin(quarter) * u, 1.0 - (1.0 - np.cos(quarter)) * u * u)
    return 0.5 * (a + b) + 2.0 * gamma


def one_span_param(phi: np.ndarray, a: float, b: float) -> np.ndarray:
    """The parameter of angles phi on :func:`one_span_circle` over [a, b], the inverse
    of :func:`one_span_angle`: (n,) -> (n,), from ``(1 - c) sin(g) u^2 + s cos(g) u -
    sin(g) = 0`` (g half the angle from the middle), its root in [-1, 1] in a form
    without cancellation."""
    phi = np.asarray(phi, dtype=float)
    quarter = 0.25 * (b - a)
    c, s = np.cos(quarter), np.sin(quarter)
    g = 0.5 * (phi - 0.5 * (a + b))
    sg, cg = np.sin(g), np.cos(g)
    u = 2.0 * sg / (s * cg + np.sqrt((s * cg) ** 2 + 4.0 * (1.0 - c) * sg * sg))
    return a + (b - a) * 0.5 * (u + 1.0)


def _smoothness(continuity: np.ndarray | None, nbreaks: int) -> np.ndarray:
    if continuity is None:
        return np.zeros(max(nbreaks - 2, 0), dtype=np.int64)
    return np.asarray(continuity, dtype=np.int64)


@dataclass(frozen=True, kw_only=True)
class RationalCurve:
    """A rational curve as Bézier pieces in homogeneous form.

    breaks : (m + 1,) float, the pieces' parameter ranges
    coefficients : (m, d + 1, D + 1) float, homogeneous (D = 2 or 3)
    angular : bool
        The parameter is :func:`angle_to_param` of the original curve's angle
        (breaks are angles), not the original parameter itself.
    one_span : bool
        Angular as one quartic span over the whole range (:func:`one_span_circle`,
        :func:`one_span_angle`), not the chain of arcs.
    continuity : (m - 1,) int or None
        How many derivatives of the homogeneous form are continuous at each interior
        break (None: 0 at each, the pieces only meet).
    """

    breaks: np.ndarray
    coefficients: np.ndarray
    angular: bool = False
    one_span: bool = False
    continuity: np.ndarray | None = None

    @property
    def smoothness(self) -> np.ndarray:
        """(m - 1,) int: :attr:`continuity`, zeros where not given."""
        return _smoothness(self.continuity, len(self.breaks))

    def angles(self, t: np.ndarray) -> np.ndarray:
        """The original curve's angle at parameters t of an angular curve: (n,) -> (n,)."""
        if not self.angular:
            raise GeometryError("only an angular curve has angles")
        if self.one_span:
            return one_span_angle(t, float(self.breaks[0]), float(self.breaks[-1]))
        return param_to_angle(t, self.breaks)

    @property
    def degree(self) -> int:
        return int(self.coefficients.shape[1]) - 1

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """Points at parameters t (n,) -> (n, D), each in its piece (the end pieces
        continue beyond the ends)."""
        from .bernstein import evaluate, rational_points

        t = np.asarray(t, dtype=float)
        i = _piece_of(t, self.breaks)
        local = (t - self.breaks[i]) / (self.breaks[i + 1] - self.breaks[i])
        out = np.empty((len(t), self.coefficients.shape[-1]))
        for k in np.unique(i).tolist():
            sel = i == k
            out[sel] = evaluate(self.coefficients[k], local[sel], 1)
        return rational_points(out)


@dataclass(frozen=True, kw_only=True)
class RationalSurface:
    """A rational surface as a grid of Bézier patches in homogeneous form.

    ubreaks : (mu + 1,); vbreaks : (mv + 1,)
    coefficients : (mu, mv, p + 1, q + 1, 4) float
    angular : (bool, bool), per parameter as in :class:`RationalCurve`
    one_span : (bool, bool), per parameter as :attr:`RationalCurve.one_span`
    ucontinuity : (mu - 1,) int or None; vcontinuity : (mv - 1,) int or None
        Per parameter as :attr:`RationalCurve.continuity`.
    """

    ubreaks: np.ndarray
    vbreaks: np.ndarray
    coefficients: np.ndarray
    angular: tuple[bool, bool] = (False, False)
    one_span: tuple[bool, bool] = (False, False)
    ucontinuity: np.ndarray | None = None
    vcontinuity: np.ndarray | None = None

    def params(self, uv: np.ndarray) -> np.ndarray:
        """The original surface's (u, v) -> this one's parameters: angles through
        :func:`angle_to_param` (or :func:`one_span_param`), the rest as they are.
        (n, 2) -> (n, 2)."""
        out = np.array(uv, dtype=float).reshape(-1, 2)
        for k, breaks in enumerate((self.ubreaks, self.vbreaks)):
            if self.one_span[k]:
                out[:, k] = one_span_param(out[:, k], float(breaks[0]), float(breaks[-1]))
            elif self.angular[k]:
                out[:, k] = angle_to_param(out[:, k], breaks)
        return out

    @property
    def smoothness(self) -> tuple[np.ndarray, np.ndarray]:
        """((mu - 1,), (mv - 1,)) int: the continuity per parameter, zeros where not given."""
        return _smoothness(self.ucontinuity, len(self.ubreaks)), _smoothness(self.vcontinuity, len(self.vbreaks))

    @property
    def degrees(self) -> tuple[int, int]:
        return int(self.coefficients.shape[2]) - 1, int(self.coefficients.shape[3]) - 1

    def evaluate(self, uv: np.ndarray) -> np.ndarray:
        """Points at parameters (n, 2) -> (n, 3), each in its patch."""
        from .bernstein import evaluate, rational_points

        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        i, j = _piece_of(uv[:, 0], self.ubreaks), _piece_of(uv[:, 1], self.vbreaks)
        lu = (uv[:, 0] - self.ubreaks[i]) / (self.ubreaks[i + 1] - self.ubreaks[i])
        lv = (uv[:, 1] - self.vbreaks[j]) / (self.vbreaks[j + 1] - self.vbreaks[j])
        out = np.empty((len(uv), 4))
        key = i * len(self.vbreaks) + j
        for k in np.unique(key).tolist():
            sel = key == k
            out[sel] = evaluate(self.coefficients[i[sel][0], j[sel][0]], np.stack([lu[sel], lv[sel]], -1), 2)
        return rational_points(out)


def _frame(x, y, z=None):
    out = [np.asarray(x, dtype=float), np.asarray(y, dtype=float)]
    if z is not None:
        out.append(np.asarray(z, dtype=float))
    return out


def line(origin, direction, t0: float, t1: float) -> RationalCurve:
    """``origin + t direction`` on [t0, t1]: one piece of degree 1."""
    o, d = np.asarray(origin, dtype=float), np.asarray(direction, dtype=float)
    pts = np.stack([o + t0 * d, o + t1 * d])
    return RationalCurve(breaks=np.array([t0, t1]), coefficients=np.concatenate([pts, np.ones((2, 1))], -1)[None])


def ellipse(centre, xdir, ydir, rx: float, ry: float, a: float, b: float, one_span: bool = False) -> RationalCurve:
    """``centre + rx cos s xdir + ry sin s ydir`` (Open CASCADE's circle with rx = ry,
    its ellipse; 2-D or 3-D) on the angles [a, b], in the rational parameter: the
    chain of arcs, or with ``one_span`` (and more than one arc's angle) the one
    quartic span of :func:`one_span_circle`."""
    c = np.asarray(centre, dtype=float)
    x, y = _frame(xdir, ydir)
    breaks, unit, one_span = _circle_pieces(a, b, one_span)  # unit: (m, d + 1, 3)
    pts = c * unit[..., 2:] + rx * unit[..., :1] * x + ry * unit[..., 1:2] * y
    hom = np.concatenate([pts, unit[..., 2:]], -1)
    return RationalCurve(
        breaks=breaks, coefficients=hom, angular=True, one_span=one_span, continuity=arc_continuity(breaks)
    )


def _grid(ubreaks, vbreaks, hom, angular, ucont=None, vcont=None, one_span=(False, False)) -> RationalSurface:
    return RationalSurface(
        ubreaks=ubreaks,
        vbreaks=vbreaks,
        coefficients=hom,
        angular=angular,
        one_span=one_span,
        ucontinuity=ucont,
        vcontinuity=vcont,
    )


def _circle_pieces(a: float, b: float, one_span: bool = False) -> tuple[np.ndarray, np.ndarray, bool]:
    """The breaks and :func:`unit_circle` coefficients of the angles [a, b]; with
    ``one_span`` (where more than one arc's angle and at most
    :data:`ONE_SPAN_MAX_ANGLE`, and not within :func:`quadratic_arcs`) the one span
    of :func:`one_span_circle` instead; and whether it is that."""
    breaks = arc_breaks(a, b)
    if one_span and len(breaks) > 2 and b - a <= ONE_SPAN_MAX_ANGLE and smooth_arcs():
        return np.array([a, b], dtype=float), one_span_circle(a, b), True
    return breaks, unit_circle(breaks), False


def plane(origin, xdir, ydir, u: tuple[float, float], v: tuple[float, float]) -> RationalSurface:
    """``origin + u xdir + v ydir`` (Open CASCADE's plane) on a rectangle: one bilinear patch."""
    o = np.asarray(origin, dtype=float)
    x, y = _frame(xdir, ydir)
    uu, vv = np.array(u, dtype=float), np.array(v, dtype=float)
    pts = o + uu[:, None, None] * x + vv[None, :, None] * y
    hom = np.concatenate([pts, np.ones((2, 2, 1))], -1)
    return _grid(uu, vv, hom[None, None], (False, False))


def cylinder(origin, xdir, ydir, zdir, radius: float, u, v) -> RationalSurface:
    """``origin + r (cos u xdir + sin u ydir) + v zdir`` (``ElSLib::CylinderValue``)."""
    return cone(origin, xdir, ydir, zdir, radius, 0.0, u, v)


def cone(origin, xdir, ydir, zdir, radius: float, semi_angle: float, u, v) -> RationalSurface:
    """``origin + (r + v sin A)(cos u xdir + sin u ydir) + v cos A zdir`` (``ElSLib::ConeValue``)."""
    o = np.asarray(origin, dtype=float)
    x, y, z = _frame(xdir, ydir, zdir)
    ub = arc_breaks(*u)
    unit = unit_circle(ub)  # (mu, 4, 3): cos w, sin w, w
    vv = np.array(v, dtype=float)
    rv = radius + vv * np.sin(semi_angle)  # (2,)
    cw, sw, w = unit[..., 0], unit[..., 1], unit[..., 2]  # (mu, 4)
    pts = (  # (mu, 4, 2, 3)
        o * w[:, :, None, None]
        + (rv[None, None, :, None] * cw[:, :, None, None]) * x
        + (rv[None, None, :, None] * sw[:, :, None, None]) * y
        + (np.cos(semi_angle) * vv[None, None, :, None] * w[:, :, None, None]) * z
    )
    weight = np.broadcast_to(w[:, :, None, None], pts.shape[:3] + (1,))
    hom = np.concatenate([pts, weight], -1)[:, None]  # (mu, 1, 4, 2, 4)
    return _grid(ub, vv, hom, (True, False), arc_continuity(ub))


def sphere(origin, xdir, ydir, zdir, radius: float, u, v, one_span_u: bool = False) -> RationalSurface:
    """``origin + r cos v (cos u xdir + sin u ydir) + r sin v zdir`` (``ElSLib::SphereValue``)."""
    return torus(origin, xdir, ydir, zdir, 0.0, radius, u, v, one_span_u)


def torus(origin, xdir, ydir, zdir, major: float, minor: float, u, v, one_span_u: bool = False) -> RationalSurface:
    """``origin + (R + r cos v)(cos u xdir + sin u ydir) + r sin v zdir``
    (``ElSLib::TorusValue``; the sphere is R = 0); with ``one_span_u`` its u as one
    span where :func:`_circle_pieces` allows it."""
    o = np.asarray(origin, dtype=float)
    x, y, z = _frame(xdir, ydir, zdir)
    ub, cu, span = _circle_pieces(*u, one_span_u)  # (mu, 4, 3), or (1, 5, 3) as one span
    vb = arc_breaks(*v)
    cv = unit_circle(vb)  # (mv, 4, 3)
    # homogeneous A(v) = R w_v + r cos_v, and r sin_v, w_v: (mv, 4)
    av = major * cv[..., 2] + minor * cv[..., 0]
    sv, wv = minor * cv[..., 1], cv[..., 2]
    cwu, swu, wu = cu[..., 0], cu[..., 1], cu[..., 2]  # (mu, 4)

    def outer(f, g):  # (mu, 4) x (mv, 4) -> (mu, mv, 4, 4, 1)
        return np.einsum("ai,bj->abij", f, g)[..., None]

    pts = outer(wu, wv) * o + outer(cwu, av) * x + outer(swu, av) * y + outer(wu, sv) * z
    hom = np.concatenate([pts, outer(wu, wv)], -1)
    return _grid(ub, vb, hom, (True, True), arc_continuity(ub), arc_continuity(vb), (span, False))


def bspline_surface(uknots, vknots, p: int, q: int, poles, weights=None, u=None, v=None) -> RationalSurface:
    """A clamped (rational) B-spline surface as Bézier patches over [u0, u1] x [v0, v1]
    (default: its domain), those ranges made breakpoints.

    uknots : (nu + p + 1,); vknots : (nv + q + 1,); poles : (nu, nv, 3); weights : (nu, nv)
    """
    from .extraction import bezier_pieces

    poles = np.asarray(poles, dtype=float)
    w = np.ones(poles.shape[:2]) if weights is None else np.asarray(weights, dtype=float)
    hom = np.concatenate([poles * w[..., None], w[..., None]], -1)
    u = (None, None) if u is None else u
    v = (None, None) if v is None else v
    pu = bezier_pieces(uknots, p, hom, axis=0, lo=u[0], hi=u[1])  # (mu, p + 1, nv, 4)
    pv = bezier_pieces(vknots, q, pu.coefficients, axis=2, lo=v[0], hi=v[1])  # (mv, q + 1, mu, p + 1, 4)
    coeffs = np.ascontiguousarray(pv.coefficients.transpose(2, 0, 3, 1, 4))
    return _grid(pu.breaks, pv.breaks, coeffs, (False, False), pu.continuity, pv.continuity)


def bspline_curve(knots, degree: int, poles, weights=None, t0=None, t1=None) -> RationalCurve:
    """A clamped (rational) B-spline curve (2-D or 3-D) as Bézier pieces on [t0, t1]."""
    from .extraction import bezier_pieces

    poles = np.asarray(poles, dtype=float)
    w = np.ones(len(poles)) if weights is None else np.asarray(weights, dtype=float)
    hom = np.concatenate([poles * w[:, None], w[:, None]], -1)
    pieces = bezier_pieces(knots, degree, hom, axis=0, lo=t0, hi=t1)
    return RationalCurve(breaks=pieces.breaks, coefficients=pieces.coefficients, continuity=pieces.continuity)


def extrusion(curve: RationalCurve, direction, v: tuple[float, float]) -> RationalSurface:
    """``C(u) + v direction`` (Open CASCADE's surface of linear extrusion) for v in [v0, v1]."""
    dvec = np.asarray(direction, dtype=float)
    vv = np.array(v, dtype=float)
    c = curve.coefficients  # (m, d + 1, 4)
    pts = c[:, :, None, :3] + vv[None, None, :, None] * dvec * c[:, :, None, 3:]
    w = np.broadcast_to(c[:, :, None, 3:], pts.shape[:3] + (1,))
    hom = np.concatenate([pts, w], -1)[:, None]  # (m, 1, d + 1, 2, 4)
    return _grid(curve.breaks, vv, hom, (curve.angular, False), curve.smoothness)


def revolution(curve: RationalCurve, origin, axis, u: tuple[float, float], one_span_u: bool = False) -> RationalSurface:
    """``curve(v)`` turned by the angle u about the axis through ``origin`` along
    ``axis`` (Open CASCADE's surface of revolution: counter-clockwise about the axis);
    with ``one_span_u`` its u as one span where :func:`_circle_pieces` allows it."""
    o = np.asarray(origin, dtype=float)
    z = np.asarray(axis, dtype=float)
    z = z / np.linalg.norm(z)
    ub, cu, span = _circle_pieces(*u, one_span_u)  # (mu, 4, 3), or (1, 5, 3) as one span
    c = curve.coefficients  # (mv, d + 1, 4)
    dh = c[..., :3] - o * c[..., 3:]  # homogeneous offset from the axis origin
    axial = (dh @ z)[..., None] * z
    radial = dh - axial
    perp = np.cross(z, dh)

    def outer(f, g):  # (mu, 4) x (mv, d + 1, 3) -> (mu, mv, 4, d + 1, 3)
        return np.einsum("ai,bjx->abijx", f, g)

    wc = c[..., 3:]
    pts = outer(cu[..., 2], o * wc + axial) + outer(cu[..., 0], radial) + outer(cu[..., 1], perp)
    w = np.einsum("ai,bj->abij", cu[..., 2], c[..., 3])[..., None]
    hom = np.concatenate([pts, w], -1)
    return _grid(ub, curve.breaks, hom, (True, curve.angular), arc_continuity(ub), curve.smoothness, (span, False))
