"""The CAD route's mathematics (docs/design.md, "CAD parts"): Bernstein products,
Bézier extraction, a knot box's polynomial composed with rational curves and
surfaces, conics in their rational parameter, pcurves. Invariants on seeded random
input, each against a direct evaluation that shares no code with the step tested
(the lattice by :meth:`Lattice.evaluate`, surfaces by Open CASCADE's ``ElSLib``
formulas written out here)."""

import numpy as np
import pytest

from ffd2step.app.edits import noise, twist
from ffd2step.cad import bernstein as bz
from ffd2step.cad import conics, pcurves
from ffd2step.cad.compose import (
    OCC_MAX_DEGREE,
    DegreeError,
    box_map,
    box_nets,
    compose,
    compose_curve,
    compose_surface,
    degree_bound,
    predicted_degrees,
)
from ffd2step.cad.extraction import bezier_pieces, evaluate_bspline, from_pieces, insert_knot
from ffd2step.errors import GeometryError
from ffd2step.geometry.box_frame import Frame, rotation_frame
from ffd2step.geometry.lattice import Lattice, identity_lattice

SEEDS = range(8)


def random_knots(rng, degree: int, count: int, lo=0.0, hi=1.0) -> np.ndarray:
    """Clamped knots on [lo, hi], interior ones random, some repeated up to the degree."""
    inner = np.sort(rng.uniform(lo, hi, count - degree - 1))
    if len(inner) > 1 and degree > 1 and rng.random() < 0.5:
        inner[1] = inner[0]
    return np.concatenate([np.full(degree + 1, lo), inner, np.full(degree + 1, hi)])


def random_lattice(rng, degree=None, spans=None, frame: str | None = None) -> Lattice:
    """A lattice over a random box: random degrees and spans, twisted, noisy, its
    frame rotated or sheared or the identity, its interior knots random."""
    degree = tuple(rng.integers(1, 4, 3)) if degree is None else degree
    spans = tuple(rng.integers(1, 4, 3)) if spans is None else spans
    lo = rng.uniform(-5, 5, 3)
    bounds = np.array([lo, lo + rng.uniform(0.5, 4, 3)])
    kind = frame if frame is not None else rng.choice(["identity", "rotated", "sheared"])
    if kind == "rotated":
        fr = rotation_frame(rng.uniform(-3, 3, 3), rng.uniform(-60, 60, 3))
    elif kind == "sheared":
        fr = Frame(origin=rng.uniform(-3, 3, 3), axes=np.eye(3) + rng.uniform(-0.4, 0.4, (3, 3)))
    else:
        fr = None
    lat = identity_lattice(bounds, degree, tuple(int(k + s) for k, s in zip(degree, spans)), frame=fr)
    knots = tuple(random_knots(rng, lat.degree[a], lat.counts[a], lat.knots[a][0], lat.knots[a][-1]) for a in range(3))
    cp = twist(lat.control_points, lat.box, int(rng.integers(0, 3)), float(rng.uniform(-40, 40)))
    cp = noise(cp, lat.box, 0.03, int(rng.integers(0, 1000)))
    return Lattice(lat.degree, knots, cp, frame=lat.frame)


def scale_of(lat: Lattice) -> float:
    return float(np.abs(lat.control_points).max())


# --- Bernstein polynomials ------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("nvar", [1, 2])
def test_product_is_the_product_of_values(seed, nvar):
    rng = np.random.default_rng(seed)
    da = tuple(rng.integers(0, 7, nvar))
    db = tuple(rng.integers(0, 7, nvar))
    a = rng.normal(size=tuple(d + 1 for d in da) + (1, 3))  # broadcasts against b's (4, 1)
    b = rng.normal(size=tuple(d + 1 for d in db) + (4, 1))
    c = bz.product(a, b, nvar)
    assert bz.degrees(c, nvar) == tuple(x + y for x, y in zip(da, db))
    x = rng.uniform(-0.2, 1.2, (50, nvar))
    assert np.allclose(bz.evaluate(c, x, nvar), bz.evaluate(a, x, nvar) * bz.evaluate(b, x, nvar), rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_powers_elevation_and_subdivision_keep_values(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(int(rng.integers(1, 5)), int(rng.integers(1, 5)), 2))
    x = rng.uniform(0, 1, (40, 2))
    va = bz.evaluate(a, x, 2)
    for k, pk in enumerate(bz.power(a, 4, 2)):
        assert np.allclose(bz.evaluate(pk, x, 2), va**k, atol=1e-12)
    up = bz.elevate(a, (a.shape[0] + 3, a.shape[1] + 1), 2)
    assert np.allclose(bz.evaluate(up, x, 2), va, atol=1e-13)
    lo, hi = bz.subdivide(a, 0.3, axis=1)
    inside = x[:, 1] < 0.3
    xl = np.stack([x[inside, 0], x[inside, 1] / 0.3], -1)
    xh = np.stack([x[~inside, 0], (x[~inside, 1] - 0.3) / 0.7], -1)
    assert np.allclose(bz.evaluate(lo, xl, 2), va[inside], atol=1e-13)
    assert np.allclose(bz.evaluate(hi, xh, 2), va[~inside], atol=1e-13)


# --- Bézier extraction ----------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
def test_extraction_reproduces_a_rational_bspline(seed):
    """Knot insertion and extraction in homogeneous form keep the curve (the rational
    point, not only the homogeneous one), pieces restricted to [lo, hi] included."""
    rng = np.random.default_rng(seed)
    p = int(rng.integers(1, 6))
    n = p + 1 + int(rng.integers(0, 7))
    t = random_knots(rng, p, n, -1.0, 2.0)
    poles = rng.normal(size=(n, 3))
    w = rng.uniform(0.3, 3.0, n)
    hom = np.concatenate([poles * w[:, None], w[:, None]], -1)
    x = rng.uniform(-1, 2, 300)
    ref = bz.rational_points(evaluate_bspline(t, p, hom, x))
    k2, h2 = insert_knot(t, p, hom, float(rng.uniform(-1, 2)), int(rng.integers(1, p + 1)) if p > 1 else 1)
    assert np.allclose(bz.rational_points(evaluate_bspline(k2, p, h2, x)), ref, atol=1e-12)
    lo, hi = sorted(rng.uniform(-1, 2, 2))
    pieces = bezier_pieces(t, p, hom, lo=lo, hi=hi)
    assert pieces.breaks[0] == lo and pieces.breaks[-1] == hi
    curve = conics.RationalCurve(breaks=pieces.breaks, coefficients=pieces.coefficients)
    inside = (x >= lo) & (x <= hi)
    assert np.allclose(curve.evaluate(x[inside]), ref[inside], atol=1e-12)
    knots, back = from_pieces(pieces.breaks, pieces.coefficients)
    assert np.allclose(bz.rational_points(evaluate_bspline(knots, p, back, x[inside])), ref[inside], atol=1e-12)
    # a range past the domain by rounding is the domain, its ends kept; further, refused
    rounding = 1e-15 * 3.0
    whole = bezier_pieces(t, p, hom, lo=-1.0 - rounding, hi=2.0 + rounding)
    assert whole.breaks[0] == -1.0 - rounding and whole.breaks[-1] == 2.0 + rounding
    with pytest.raises(GeometryError, match="not inside"):
        bezier_pieces(t, p, hom, lo=-1.0 - 1e-9)


@pytest.mark.parametrize("seed", SEEDS)
def test_box_nets_are_the_lattice_in_each_box(seed):
    """The Bézier net of every knot box, evaluated in the box's own coordinates from
    world points (through the frame), is the lattice there: Lattice.evaluate with the
    box's spans, inside and outside the box (the box's polynomial continues)."""
    rng = np.random.default_rng(seed)
    lat = random_lattice(rng)
    nets = box_nets(lat)
    box = lat.box
    local = rng.uniform(box[0] - 0.2 * (box[1] - box[0]), box[1] + 0.2 * (box[1] - box[0]), (400, 3))
    spans = lat.find_spans(np.clip(local, box[0], box[1]))
    world = lat.frame.to_world(local)
    for key in {tuple(s) for s in spans.tolist()}:
        sel = np.all(spans == key, axis=1)
        bm = box_map(lat, key, nets)
        direct = lat.evaluate(local[sel], spans[sel])  # far outside a short span: large values
        assert np.abs(bm.evaluate(world[sel]) - direct).max() <= 1e-12 * max(scale_of(lat), np.abs(direct).max())


# --- composition --------------------------------------------------------------


def random_patch(rng, lat: Lattice, span, nvar: int, degrees=None, spread=0.3):
    """A rational Bézier patch (homogeneous, world) of random degrees and weights
    whose control points lie in (and a little around) the knot box ``span``."""
    degrees = tuple(rng.integers(1, 5, nvar)) if degrees is None else degrees
    lo = np.array([lat.knots[a][span[a]] for a in range(3)])
    h = np.array([lat.knots[a][span[a] + 1] for a in range(3)]) - lo
    box_xyz = rng.uniform(-spread, 1 + spread, tuple(d + 1 for d in degrees) + (3,))
    world = lat.frame.to_world(lo + box_xyz * h)
    w = rng.uniform(0.2, 4.0, world.shape[:-1])
    return np.concatenate([world * w[..., None], w[..., None]], -1)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("nvar", [1, 2])
def test_composition_is_the_lattice_on_the_patch(seed, nvar):
    """R(S(u, v)) by Lattice.evaluate at random (u, v) equals the composed rational
    patch there, to 1e-12 of the control points' size; random degrees (lattice 1-3,
    patch 1-4), weights, knots, frames (rotated, sheared), twist and noise. The
    degree is the generic n p: random patches depend on every parameter."""
    rng = np.random.default_rng(100 + seed)
    lat = random_lattice(rng)
    span = lat.find_spans(lat.box.mean(axis=0)[None])[0]
    bm = box_map(lat, span)
    patch = random_patch(rng, lat, span, nvar)
    out = compose(patch, bm, nvar)
    pdeg = bz.degrees(patch, nvar)
    assert bz.degrees(out, nvar) == predicted_degrees(patch, bm, nvar) == degree_bound(pdeg, lat.degree)
    x = rng.uniform(0, 1, (200, nvar))
    on_patch = bz.rational_points(bz.evaluate(patch, x, nvar))
    direct = lat.evaluate(lat.frame.to_local(on_patch), np.broadcast_to(span, (len(x), 3)))
    composed = bz.rational_points(bz.evaluate(out, x, nvar))
    assert np.abs(composed - direct).max() <= 1e-12 * scale_of(lat)
    assert np.all(out[..., 3] > 0)  # the image's weights are the input's powers: positive


@pytest.mark.parametrize("seed", SEEDS)
def test_degrees_drop_where_a_box_coordinate_does_not_vary(seed):
    """The paper's Table 1, for rational patches: in an axis-aligned frame, a plane
    spanned by x and y has bidegree (kx, ky); a cylinder along z (3 (kx + ky), kz) and
    a sphere (3 (kx + ky), 3 n), its angles in C1 chains of cubic arcs. Still exact
    (checked against the lattice)."""
    rng = np.random.default_rng(200 + seed)
    lat = random_lattice(rng, spans=(1, 1, 1), frame="identity")
    kx, ky, kz = lat.degree
    c = lat.box.mean(axis=0)
    r = 0.3 * float(np.min(lat.box[1] - lat.box[0]))
    bm = box_map(lat, lat.degree)
    cases = [
        (conics.plane(c, [1, 0, 0], [0, 1, 0], (-r, r), (-r, r)), (kx, ky)),
        (conics.cylinder(c, [1, 0, 0], [0, 1, 0], [0, 0, 1], r, (0.2, 5.0), (-r, r)), (3 * (kx + ky), kz)),
        (
            conics.sphere(c, [1, 0, 0], [0, 1, 0], [0, 0, 1], r, (0.0, 2 * np.pi), (-1.5, 1.5)),
            (3 * (kx + ky), 3 * (kx + ky + kz)),
        ),
    ]
    for surface, expected in cases:
        image = compose_surface(surface, bm)
        assert image.degrees == expected
        uv = np.stack(
            [
                rng.uniform(surface.ubreaks[0], surface.ubreaks[-1], 200),
                rng.uniform(surface.vbreaks[0], surface.vbreaks[-1], 200),
            ],
            -1,
        )
        direct = lat.evaluate(surface.evaluate(uv), np.broadcast_to(lat.degree, (200, 3)))
        assert np.abs(image.evaluate(uv) - direct).max() <= 1e-12 * scale_of(lat)


def test_degree_above_open_cascade_is_refused_before_the_work():
    rng = np.random.default_rng(5)
    lat = random_lattice(rng, degree=(3, 3, 3), spans=(1, 1, 1), frame="rotated")
    bm = box_map(lat, lat.degree)
    patch = random_patch(rng, lat, lat.degree, 2, degrees=(3, 2))
    surface = conics.RationalSurface(
        ubreaks=np.array([0.0, 1.0]), vbreaks=np.array([0.0, 1.0]), coefficients=patch[None, None]
    )
    assert predicted_degrees(patch, bm, 2) == (27, 18) and 27 > OCC_MAX_DEGREE
    with pytest.raises(DegreeError, match="27 x 18"):
        compose_surface(surface, bm, "the test patch")


# --- conics and elementary surfaces ------------------------------------------


def elslib(kind: str, u: np.ndarray, v: np.ndarray, o, x, y, z, a: float, b: float = 0.0) -> np.ndarray:
    """Open CASCADE's ElSLib values, written out: (n,) u, v -> (n, 3)."""
    cu, su = np.cos(u)[:, None], np.sin(u)[:, None]
    if kind == "cylinder":
        return o + a * (cu * x + su * y) + v[:, None] * z
    if kind == "cone":
        r = a + v[:, None] * np.sin(b)
        return o + r * (cu * x + su * y) + v[:, None] * np.cos(b) * z
    if kind == "sphere":
        return o + a * np.cos(v)[:, None] * (cu * x + su * y) + a * np.sin(v)[:, None] * z
    rr = a + b * np.cos(v)[:, None]
    return o + rr * (cu * x + su * y) + b * np.sin(v)[:, None] * z


@pytest.mark.parametrize("seed", SEEDS)
def test_conics_are_exact_in_their_rational_parameter(seed):
    """A circle or ellipse in the rational parameter t is the conic at the angle
    param_to_angle(t); t equals the angle at the breaks; the two maps are inverse."""
    rng = np.random.default_rng(300 + seed)
    a = rng.uniform(-4, 4)
    b = a + rng.uniform(0.05, 2 * np.pi)
    c, x = rng.normal(size=3), rng.normal(size=3)
    x /= np.linalg.norm(x)
    y = np.cross(rng.normal(size=3), x)
    y /= np.linalg.norm(y)
    rx, ry = rng.uniform(0.1, 5, 2)
    curve = conics.ellipse(c, x, y, rx, ry, a, b)
    t = np.concatenate([curve.breaks, rng.uniform(a, b, 300)])
    phi = conics.param_to_angle(t, curve.breaks)
    assert np.allclose(phi[: len(curve.breaks)], curve.breaks, atol=1e-14)
    assert np.allclose(conics.angle_to_param(phi, curve.breaks), t, atol=1e-13)
    expected = c + rx * np.cos(phi)[:, None] * x + ry * np.sin(phi)[:, None] * y
    assert np.abs(curve.evaluate(t) - expected).max() <= 1e-14 * 10
    assert np.all(np.diff(curve.breaks) <= conics.MAX_PIECE_ANGLE * conics.ARC_SLACK + 1e-15)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_conic_as_one_span_is_exact_in_its_parameter(seed):
    """A circle or ellipse as one quartic span (a loose edge, left whole) is the conic
    at the angle one_span_angle(t), t equal to the angle at its ends, the angle rising
    with t; the two maps are inverse; every Bernstein weight is at least cos 45
    degrees up to ONE_SPAN_MAX_ANGLE, past which the chain of arcs is kept; a whole
    turn is refused (its weights would reach 0)."""
    rng = np.random.default_rng(350 + seed)
    a = rng.uniform(-4, 4)
    b = a + rng.uniform(conics.MAX_PIECE_ANGLE * conics.ARC_SLACK, conics.ONE_SPAN_MAX_ANGLE)
    c, x = rng.normal(size=2), rng.normal(size=2)
    x /= np.linalg.norm(x)
    y = np.array([-x[1], x[0]])
    rx, ry = rng.uniform(0.1, 5, 2)
    curve = conics.ellipse(c, x, y, rx, ry, a, b, one_span=True)
    assert curve.one_span and curve.angular and curve.degree == 4 and len(curve.breaks) == 2
    t = np.concatenate([[a, b], np.sort(rng.uniform(a, b, 300))])
    phi = curve.angles(t)
    assert np.allclose(phi[:2], [a, b], atol=1e-14)
    assert np.all(np.diff(phi[2:]) > 0)
    assert np.allclose(conics.one_span_param(phi, a, b), t, atol=1e-13)
    expected = c + rx * np.cos(phi)[:, None] * x + ry * np.sin(phi)[:, None] * y
    assert np.abs(curve.evaluate(t) - expected).max() <= 1e-14 * 10
    assert curve.coefficients[..., -1].min() >= np.cos(0.25 * np.pi) - 1e-12
    wide = conics.ellipse(c, x, y, rx, ry, a, a + conics.ONE_SPAN_MAX_ANGLE + 0.01, one_span=True)
    assert not wide.one_span and len(wide.breaks) > 2
    with pytest.raises(GeometryError, match="whole turn"):
        conics.one_span_circle(a, a + 2 * np.pi)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("kind", ["cylinder", "cone", "sphere", "torus", "one_span_sphere"])
def test_elementary_surfaces_are_exact_in_their_rational_parameters(seed, kind):
    """Each surface in its rational parameters is Open CASCADE's at the angles; a
    sphere with its u as one span (a face reaching a pole) too, the span taken where
    its angle allows (more than one arc, at most ONE_SPAN_MAX_ANGLE)."""
    rng = np.random.default_rng(400 + seed)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    o, (x, y, z) = rng.normal(size=3), q.T
    if rng.random() < 0.5:
        y = -y  # a left-handed gp_Ax3
    u = tuple(sorted(rng.uniform(-3, 6, 2)))
    a = float(rng.uniform(0.5, 3))
    if kind == "cylinder":
        v, b, s = (-1.0, 2.0), 0.0, conics.cylinder(o, x, y, z, a, u, (-1.0, 2.0))
    elif kind == "cone":
        b = float(rng.uniform(-1.2, 1.2))
        v, s = (-0.3, 0.4), conics.cone(o, x, y, z, a, b, u, (-0.3, 0.4))
    elif kind == "sphere":
        v, b = tuple(sorted(rng.uniform(-1.5, 1.5, 2))), 0.0
        s = conics.sphere(o, x, y, z, a, u, v)
    elif kind == "one_span_sphere":
        u = (u[0], u[0] + rng.uniform(0.5, 1.1) * conics.ONE_SPAN_MAX_ANGLE)
        v, b, kind = (-0.5 * np.pi, rng.uniform(-1.5, 1.5)), 0.0, "sphere"
        s = conics.sphere(o, x, y, z, a, u, v, one_span_u=True)
        one = len(conics.arc_breaks(*u)) > 2 and u[1] - u[0] <= conics.ONE_SPAN_MAX_ANGLE
        assert s.one_span == (one, False) and (len(s.ubreaks) == 2) == one
        assert s.degrees[0] == (4 if one else 3)
    else:
        v, b = tuple(sorted(rng.uniform(-3, 6, 2))), float(rng.uniform(0.1, 0.9) * a)
        s = conics.torus(o, x, y, z, a, b, u, v)
    uu, vv = rng.uniform(*u, 300), rng.uniform(*v, 300)
    uv = s.params(np.stack([uu, vv], -1))
    assert np.abs(s.evaluate(uv) - elslib(kind, uu, vv, o, x, y, z, a, b)).max() <= 1e-13 * 10


def test_a_padded_quarter_is_one_arc():
    """A fillet's quarter turn, padded by 1% on each side, stays one arc (one Bézier
    span, no knot inside the face); a padded half turn two."""
    pad = 0.01 * 0.5 * np.pi
    assert len(conics.arc_breaks(-pad, 0.5 * np.pi + pad)) == 2
    assert len(conics.arc_breaks(-2 * pad, np.pi + 2 * pad)) == 3
    assert len(conics.arc_breaks(0.0, 2 * np.pi)) == 5


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("kind", ["cylinder", "torus", "bspline"])
def test_transposed_surface_is_the_same_surface(seed, kind):
    """``transpose.transposed`` at ``transposed_uv`` of a point is the surface at the
    point, with the same normal (the face's orientation kept)."""
    from ffd2step.cad.transpose import transposed, transposed_uv

    rng = np.random.default_rng(1400 + seed)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    o, (x, y, z) = rng.normal(size=3), q.T
    u = tuple(sorted(rng.uniform(-3, 6, 2)))
    if kind == "cylinder":
        s = conics.cylinder(o, x, y, z, 1.5, u, (-1.0, 2.0))
    elif kind == "torus":
        s = conics.torus(o, x, y, z, 3.0, 1.0, u, tuple(sorted(rng.uniform(-3, 6, 2))))
    else:
        uk, vk = random_knots(rng, 3, 9), random_knots(rng, 2, 5)
        s = conics.bspline_surface(uk, vk, 3, 2, rng.normal(size=(9, 5, 3)), rng.uniform(0.5, 2, (9, 5)))
    t = transposed(s)
    assert t.degrees == s.degrees[::-1] and t.angular == s.angular[::-1]
    uv = np.stack([rng.uniform(s.ubreaks[0], s.ubreaks[-1], 200), rng.uniform(s.vbreaks[0], s.vbreaks[-1], 200)], -1)
    ab = transposed_uv(uv)
    assert np.abs(t.evaluate(ab) - s.evaluate(uv)).max() <= 1e-12
    h = 1e-6
    du = (s.evaluate(uv + [h, 0]) - s.evaluate(uv - [h, 0])) / (2 * h)
    dv = (s.evaluate(uv + [0, h]) - s.evaluate(uv - [0, h])) / (2 * h)
    da = (t.evaluate(ab + [h, 0]) - t.evaluate(ab - [h, 0])) / (2 * h)
    db = (t.evaluate(ab + [0, h]) - t.evaluate(ab - [0, h])) / (2 * h)
    n0, n1 = np.cross(du, dv), np.cross(da, db)
    assert np.all(np.einsum("ij,ij->i", n0, n1) > 0)
    assert np.abs(n1 - n0).max() <= 1e-6 * np.abs(n0).max()


@pytest.mark.parametrize("seed", SEEDS)
def test_revolution_and_extrusion_of_a_rational_curve(seed):
    rng = np.random.default_rng(500 + seed)
    p, n = 3, 6
    knots = random_knots(rng, p, n)
    poles, w = rng.normal(size=(n, 3)), rng.uniform(0.5, 2, n)
    curve = conics.bspline_curve(knots, p, poles, w)
    o, axis = rng.normal(size=3), rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    s = conics.revolution(curve, o, axis, (0.0, 4.0))
    vv, uu = rng.uniform(0, 1, 200), rng.uniform(0, 4, 200)
    c = curve.evaluate(vv) - o
    along = (c @ axis)[:, None] * axis
    turned = o + along + np.cos(uu)[:, None] * (c - along) + np.sin(uu)[:, None] * np.cross(axis, c)  # Rodrigues
    uv = np.stack([conics.angle_to_param(uu, s.ubreaks), vv], -1)
    assert np.abs(s.evaluate(uv) - turned).max() <= 1e-12
    d = rng.normal(size=3)
    e = conics.extrusion(curve, d, (-1.0, 2.0))
    ev = rng.uniform(-1, 2, 200)
    assert np.abs(e.evaluate(np.stack([vv, ev], -1)) - (curve.evaluate(vv) + ev[:, None] * d)).max() <= 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_composed_elementary_surface_and_conic_under_a_lattice(seed):
    """A torus and a circle arc under a random lattice: the image at (t(u), t(v)) is
    the lattice at the torus point (u, v), exactly (the box's polynomial, where a
    sheared frame puts part of the torus outside the box)."""
    rng = np.random.default_rng(600 + seed)
    lat = random_lattice(rng, spans=(1, 1, 1))
    c = lat.frame.to_world(lat.box.mean(axis=0))
    r = 0.15 * float(np.min(lat.box[1] - lat.box[0]))
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    bm = box_map(lat, lat.degree)
    s = conics.torus(c, q[0], q[1], q[2], 2 * r, r, (0.0, 2 * np.pi), (0.0, 2 * np.pi))
    image = compose_surface(s, bm)
    uu, vv = rng.uniform(0, 2 * np.pi, (2, 200))
    spans = np.broadcast_to(lat.degree, (200, 3))
    direct = lat.evaluate(lat.frame.to_local(elslib("torus", uu, vv, c, q[0], q[1], q[2], 2 * r, r)), spans)
    uv = s.params(np.stack([uu, vv], -1))
    assert np.abs(image.evaluate(uv) - direct).max() <= 1e-12 * scale_of(lat)
    arc = conics.ellipse(c, q[0], q[1], r, r, -1.0, 2.5)
    curve = compose_curve(arc, bm)
    s_ = rng.uniform(-1.0, 2.5, 200)
    pts = c + r * (np.cos(s_)[:, None] * q[0] + np.sin(s_)[:, None] * q[1])
    direct = lat.evaluate(lat.frame.to_local(pts), spans)
    assert np.abs(curve.evaluate(conics.angle_to_param(s_, arc.breaks)) - direct).max() <= 1e-12 * scale_of(lat)


# --- pcurves --------------------------------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
def test_mobius_pcurve_is_the_exact_map(seed):
    """On a conic edge in its rational parameter sigma, the line pcurve u = c + d s of
    an angular face becomes t(sigma) = angle_to_param(c + d param_to_angle(sigma)):
    the degree-1 rational pcurve equals it everywhere."""
    rng = np.random.default_rng(700 + seed)
    s0 = rng.uniform(-4, 4)
    s1 = s0 + rng.uniform(0.05, 2 * np.pi)
    edge = conics.arc_breaks(s0, s1)
    d = float(rng.choice([-1.0, 1.0]))
    c = float(rng.uniform(-3, 3))
    ends = np.sort(c + d * np.array([s0, s1]))
    face = conics.arc_breaks(ends[0] - rng.uniform(0, 1), ends[1] + rng.uniform(0, 1))
    axis = int(rng.integers(0, 2))
    curve = pcurves.mobius_line(edge, face, c, d, 0.25, axis)
    assert curve.degree == 1
    assert curve.breaks[0] == s0 and curve.breaks[-1] == edge[-1] and np.all(np.diff(curve.breaks) > 0)
    sig = np.linspace(s0, s1, 2001)
    got = curve.evaluate(sig)
    exact = conics.angle_to_param(c + d * conics.param_to_angle(sig, edge), face)
    assert np.abs(got[:, axis] - exact).max() <= 1e-13 * 10
    assert np.abs(got[:, 1 - axis] - 0.25).max() <= 1e-15
    assert np.all(curve.coefficients[..., 2] > 0)
    # one B-spline of degree 1 (what Open CASCADE gets): the pieces share their end weights
    knots, poles = from_pieces(curve.breaks, curve.coefficients)
    whole = bz.rational_points(evaluate_bspline(knots, 1, poles, sig))
    assert np.abs(whole[:, axis] - exact).max() <= 1e-13 * 10


@pytest.mark.parametrize("seed", SEEDS)
def test_fitted_pcurve_is_within_its_tolerance(seed):
    rng = np.random.default_rng(800 + seed)
    edge = conics.arc_breaks(0.0, float(rng.uniform(0.5, 6)))
    face = conics.arc_breaks(-1.0, 7.5)
    a, b = rng.uniform(0.2, 1.5, 2)

    def exact(sig):
        s = conics.param_to_angle(sig, edge)
        return np.stack([conics.angle_to_param(s + a * np.sin(b * s), face), np.cos(s)], -1)

    tol = np.array([1e-11, 3e-12])
    curve, worst = pcurves.fit(exact, edge[0], edge[-1], tol, edge)
    assert worst <= 1.0
    sig = np.linspace(edge[0], edge[-1], 4001)
    err = np.abs(curve.evaluate(sig) - exact(sig)) / tol
    assert err.max() <= 2.0  # the fit checks between its nodes; the maximum lies close by


@pytest.mark.parametrize("seed", range(4))
def test_fit_surface_within_tolerance(seed):
    """A random rational bicubic patch raised to degree 30 x 28 (its weights 0.5 to 2:
    no polynomial), two pieces per parameter, fitted: degree 7, the same parameter
    domain, within the tolerance at random points (not the fit's own check points);
    the same for a curve."""
    from ffd2step.cad.approximate import APPROX_DEGREE, fit_curve, fit_surface
    from ffd2step.cad.conics import RationalCurve, RationalSurface

    rng = np.random.default_rng(seed)
    low = rng.normal(size=(2, 2, 4, 4, 4))
    low[..., 3] = rng.uniform(0.5, 2.0, size=low.shape[:-1])
    low[..., :3] *= low[..., 3:]
    hom = np.stack([np.stack([bz.elevate(low[i, j], (30, 28), 2) for j in range(2)]) for i in range(2)])
    surface = RationalSurface(ubreaks=np.array([0.0, 0.4, 1.0]), vbreaks=np.array([-1.0, 0.0, 2.0]), coefficients=hom)
    tol = 1e-7
    fitted, err = fit_surface(surface, tol)
    assert fitted.degrees == (APPROX_DEGREE, APPROX_DEGREE) and err <= tol
    assert (fitted.ubreaks[0], fitted.ubreaks[-1], fitted.vbreaks[0], fitted.vbreaks[-1]) == (0.0, 1.0, -1.0, 2.0)
    assert set(surface.ubreaks) <= set(fitted.ubreaks) and set(surface.vbreaks) <= set(fitted.vbreaks)
    uv = np.stack([rng.uniform(0, 1, 500), rng.uniform(-1, 2, 500)], -1)
    assert np.linalg.norm(fitted.evaluate(uv) - surface.evaluate(uv), axis=1).max() <= 2 * tol
    curve = RationalCurve(breaks=np.array([0.0, 1.0]), coefficients=hom[:1, 0, :, 0])
    fitted_curve, cerr = fit_curve(curve, tol)
    t = rng.uniform(0, 1, 500)
    assert fitted_curve.degree == APPROX_DEGREE and cerr <= tol
    assert np.linalg.norm(fitted_curve.evaluate(t) - curve.evaluate(t), axis=1).max() <= 2 * tol


# --- C1 chains and knot multiplicities ------------------------------------------


def junction_derivatives(breaks: np.ndarray, coefficients: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The homogeneous first derivatives (in the global parameter) at the end of each
    piece but the last and at the start of each but the first: (m - 1, D) twice."""
    p = coefficients.shape[1] - 1
    h = np.diff(breaks)[:, None]
    end = p * (coefficients[:-1, -1] - coefficients[:-1, -2]) / h[:-1]
    start = p * (coefficients[1:, 1] - coefficients[1:, 0]) / h[1:]
    return end, start


@pytest.mark.parametrize("seed", SEEDS)
def test_arc_chain_is_homogeneously_c1(seed):
    """Random arcs up to a whole turn, an ellipse in 3-D on them (a single arc is the
    symmetric quadratic): the pieces meet with
    equal homogeneous coefficients and equal homogeneous first derivatives at every
    junction, every weight positive and within a factor 1.5; the points are on the
    ellipse at the angle param_to_angle(t), t equals the angle at the breaks, and
    angle_to_param inverts it. Under a random lattice the composed curve is C1 at
    the same junctions (products and sums of C1 pieces)."""
    rng = np.random.default_rng(900 + seed)
    a = rng.uniform(-4, 4)
    b = a + (2 * np.pi if seed % 3 == 0 else rng.uniform(0.05, 2 * np.pi))
    c, q = rng.normal(size=3), np.linalg.qr(rng.normal(size=(3, 3)))[0]
    rx, ry = rng.uniform(0.1, 5, 2)
    curve = conics.ellipse(c, q[0], q[1], rx, ry, a, b)
    hom = curve.coefficients
    # one arc has no join: the symmetric quadratic; a chain the C1 cubics
    assert curve.degree == (3 if len(curve.breaks) > 2 else 2) and np.all(curve.smoothness == 1)
    assert np.all(hom[..., 3] > 0) and hom[..., 3].max() / hom[..., 3].min() < 1.5
    size = np.abs(hom).max()
    if len(hom) > 1:
        assert np.abs(hom[:-1, -1] - hom[1:, 0]).max() <= 1e-15 * 10 * size
        end, start = junction_derivatives(curve.breaks, hom)
        assert np.abs(end - start).max() <= 1e-13 * np.abs(end).max()
    t = np.concatenate([curve.breaks, rng.uniform(a, b, 300)])
    phi = conics.param_to_angle(t, curve.breaks)
    assert np.abs(phi[: len(curve.breaks)] - curve.breaks).max() <= 1e-14 * 10
    assert np.abs(conics.angle_to_param(phi, curve.breaks) - t).max() <= 1e-13
    expected = c + rx * np.cos(phi)[:, None] * q[0] + ry * np.sin(phi)[:, None] * q[1]
    assert np.abs(curve.evaluate(t) - expected).max() <= 1e-14 * 10 * (1 + np.abs(c).max() + rx + ry)
    lat = random_lattice(rng, degree=tuple(rng.integers(1, 3, 3)), spans=(1, 1, 1))
    image = compose_curve(curve, box_map(lat, lat.degree))
    if len(hom) > 1:
        end, start = junction_derivatives(image.breaks, image.coefficients)
        assert np.abs(end - start).max() <= 1e-12 * np.abs(end).max()


@pytest.mark.parametrize("seed", SEEDS)
def test_smooth_bspline_recovers_the_input_bspline(seed):
    """A random rational B-spline cut into Bézier pieces and written back by
    smooth_bspline with the pieces' continuity is the input again: its knots of the
    input's multiplicities and its poles, to rounding. Pieces only C0 where they are
    said to be C1 keep the multiplicity of the degree there."""
    from ffd2step.cad.extraction import smooth_bspline

    rng = np.random.default_rng(1000 + seed)
    p = int(rng.integers(2, 6))
    n = p + 2 + int(rng.integers(0, 6))
    t = random_knots(rng, p, n, -1.0, 2.0)
    w = rng.uniform(0.3, 3.0, n)
    hom = np.concatenate([rng.normal(size=(n, 3)) * w[:, None], w[:, None]], -1)
    pieces = bezier_pieces(t, p, hom)
    knots, poles, mult = smooth_bspline(pieces.breaks, pieces.coefficients, pieces.continuity, 1e-12)
    assert np.array_equal(knots, t)
    assert np.abs(poles - hom).max() <= 1e-12 * np.abs(hom).max()
    assert mult.sum() == len(t)
    bent = pieces.coefficients.copy()
    bent[0, -2] += 0.1  # the first junction only C0 now
    if len(bent) > 1:
        _, _, mult = smooth_bspline(pieces.breaks, bent, np.ones(len(bent) - 1, dtype=int), 1e-12)
        assert mult[1] == p
        x = rng.uniform(pieces.breaks[0], pieces.breaks[-1], 200)
        k2, h2, _ = smooth_bspline(pieces.breaks, bent, np.ones(len(bent) - 1, dtype=int), 1e-12)
        direct = conics.RationalCurve(breaks=pieces.breaks, coefficients=bent).evaluate(x)
        assert np.abs(bz.rational_points(evaluate_bspline(k2, p, h2, x)) - direct).max() <= 1e-11


def _random_insertion(rng):
    """(knots, degree, extra): a random clamped B-spline's knots and values to insert,
    some new, some its own interior knots, no knot above the degree's multiplicity."""
    p = int(rng.integers(1, 19))
    n = p + 1 + int(rng.integers(0, 40))
    t = random_knots(rng, p, n, -1.0, 2.0)
    values, mult = np.unique(t[p + 1 : -p - 1], return_counts=True)
    extra = [float(x) for x, m in zip(values, mult) for _ in range(int(rng.integers(0, p - m + 1)))]
    extra += [float(x) for x in rng.uniform(-1.0, 2.0, int(rng.integers(0, 8)))]
    return t, p, extra


@pytest.mark.parametrize("seed", SEEDS)
def test_the_insertion_matrix_is_knot_insertion(seed):
    """The knot insertion matrix, every row at once (the Oslo algorithm), is Boehm's
    insertion one knot at a time applied to the identity (insert_knot), to rounding."""
    from ffd2step.cad.extraction import _insertion_matrix

    rng = np.random.default_rng(1100 + seed)
    for _ in range(6):
        t, p, extra = _random_insertion(rng)
        k, expected = t, np.eye(len(t) - p - 1)
        for x in sorted(extra):
            k, expected = insert_knot(k, p, expected, x, 1)
        got = _insertion_matrix(t, p, extra)
        assert got.shape == expected.shape
        assert np.abs(got - expected).max() <= 1e-14


@pytest.mark.parametrize("seed", SEEDS)
def test_banded_least_squares_is_least_squares(seed):
    """banded_lstsq on a knot insertion matrix, on a random matrix of a band that
    moves right, and on that band with its rows and columns shuffled (no band left:
    correct, only slower) is numpy's dense least squares, to rounding, and gives a
    consistent system's solution back."""
    from ffd2step.cad.extraction import _insertion_matrix, banded_lstsq

    rng = np.random.default_rng(1200 + seed)
    t, p, extra = _random_insertion(rng)
    band = rng.normal(size=(80, 50)) * (np.abs(np.arange(80)[:, None] * 50 / 80 - np.arange(50)[None, :]) < 4)
    shuffled = band[rng.permutation(80)][:, rng.permutation(50)]
    for a in (_insertion_matrix(t, p, extra), band, shuffled):
        y = rng.normal(size=(a.shape[1], 2))
        assert np.abs(banded_lstsq(a, a @ y) - y).max() <= 1e-12 * np.abs(y).max()
        b = rng.normal(size=(len(a), 3))  # inconsistent: the dense solution is itself this accurate
        x = np.linalg.lstsq(a, b, rcond=None)[0]
        assert np.abs(banded_lstsq(a, b) - x).max() <= 1e-10 * np.abs(x).max()


def test_banded_least_squares_on_a_band_that_is_not_monotone():
    """A row reaching less far right than the one above it (not a knot insertion
    matrix) still gives numpy's dense least squares."""
    from ffd2step.cad.extraction import banded_lstsq

    rng = np.random.default_rng(1300)
    a = rng.normal(size=(40, 30)) * (np.abs(np.arange(40)[:, None] * 30 / 40 - np.arange(30)[None, :]) < 3)
    a[10, 12:] = 0.0
    a[25, :] = 0.0
    a[25, 3] = 1.0
    b = rng.normal(size=(40, 2))
    x = np.linalg.lstsq(a, b, rcond=None)[0]
    assert np.abs(banded_lstsq(a, b) - x).max() <= 1e-12 * np.abs(x).max()
