"""Prisms over random simple non-convex polygons (star, L, comb, spiral) with n-gon caps,
turned to face each of +-x, +-y, +-z and random directions (property tests).

The oracles share nothing with the pipeline: the identity lattice must give the
analytic area and volume; a random lattice the volume of a dense vertex-FFD
subdivision of the prism (trimesh's subdivision, caps as signed fans, Richardson
extrapolated); and every planar region must pass the input area invariant."""

import numpy as np
import pytest
from conftest import subdivided_volume
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ffd2step
from ffd2step.app.edits import noise, twist
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.occ_impl import area_volume, read_step

SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
DIRECTIONS = [*np.eye(3), *-np.eye(3), "random"]


def star(rng):
    k = int(rng.integers(4, 9))
    angle = np.arange(2 * k) * np.pi / k + rng.uniform(-0.2, 0.2, 2 * k) * np.pi / k
    radius = np.where(np.arange(2 * k) % 2 == 0, 1.0, rng.uniform(0.25, 0.6)) * rng.uniform(0.9, 1.1, 2 * k)
    return np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)


def ell(rng):
    w, h = rng.uniform(1, 3, 2)
    a, b = rng.uniform(0.2, 0.8) * w, rng.uniform(0.2, 0.8) * h
    return np.array([[0, 0], [w, 0], [w, b], [a, b], [a, h], [0, h]])


def comb(rng):
    n = int(rng.integers(2, 6))
    p, w = 1.0, rng.uniform(0.3, 0.7)
    base, height = rng.uniform(0.2, 0.5), rng.uniform(1.0, 2.0)
    width = (n - 1) * p + w
    pts = [(0.0, 0.0), (width, 0.0), (width, height)]
    for t in range(n - 1, 0, -1):
        pts += [(t * p, height), (t * p, base), ((t - 1) * p + w, base), ((t - 1) * p + w, height)]
    pts.append((0.0, height))
    return np.array(pts)


def spiral(rng):
    turns, m = rng.uniform(1.1, 1.8), 24
    theta = np.linspace(0, 2 * np.pi * turns, m)
    gap, thick = 0.3, rng.uniform(0.1, 0.2)
    outer = 1.0 + gap * theta / (2 * np.pi)
    inner = outer - thick
    a = np.stack([outer * np.cos(theta), outer * np.sin(theta)], axis=1)
    b = np.stack([inner * np.cos(theta), inner * np.sin(theta)], axis=1)[::-1]
    return np.concatenate([a, b])


SHAPES = {"star": star, "L": ell, "comb": comb, "spiral": spiral}


def ccw(poly):
    x, y = poly[:, 0], poly[:, 1]
    signed = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    return (poly, signed) if signed > 0 else (poly[::-1].copy(), -signed)


def rotation_to(direction, rng) -> np.ndarray:
    """A rotation taking +z to ``direction`` (unit), with a random spin about it."""
    if isinstance(direction, str):
        direction = rng.normal(size=3)
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    helper = np.eye(3)[int(np.argmin(np.abs(d)))]
    e1 = np.cross(helper, d)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    spin = rng.uniform(0, 2 * np.pi)
    e1, e2 = np.cos(spin) * e1 + np.sin(spin) * e2, -np.sin(spin) * e1 + np.cos(spin) * e2
    return np.stack([e1, e2, d], axis=1)  # columns: x, y, z of the prism in the world


def prism(poly, height, rot, shift):
    """Vertices (2n, 3), polygons: two n-gon caps and n quads, outward."""
    n = len(poly)
    local = np.concatenate([np.c_[poly, np.zeros(n)], np.c_[poly, np.full(n, height)]])
    v = local @ rot.T + shift
    faces = [list(range(n))[::-1], list(range(n, 2 * n))]
    faces += [[i, (i + 1) % n, n + (i + 1) % n, n + i] for i in range(n)]
    return v, faces


def dense_volume(v, faces, lattice) -> float:
    """Vertex-FFD volume of the subdivided prism, Richardson-extrapolated (error ~ h^2).
    Caps are signed fans from their first corner: exact for any simple polygon, since
    the volume integral over overlapping fan triangles of opposite sign cancels."""
    tri = [[f[0], f[k], f[k + 1]] for f in faces for k in range(1, len(f) - 1)]
    tri = np.array(tri)
    coarse, fine = (subdivided_volume(v, tri, lattice, levels) for levels in (5, 6))
    return (4 * fine - coarse) / 3


@st.composite
def prisms(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    shape = draw(st.sampled_from(sorted(SHAPES)))
    d = draw(st.sampled_from(range(len(DIRECTIONS))))
    poly, area = ccw(SHAPES[shape](rng))
    height = float(rng.uniform(0.3, 2.0))
    rot = rotation_to(DIRECTIONS[d], rng)
    v, faces = prism(poly, height, rot, rng.uniform(-5, 5, 3))
    perimeter = float(np.linalg.norm(poly - np.roll(poly, -1, axis=0), axis=1).sum())
    return v, faces, area, perimeter, height, seed


def write_and_read(tmp_path_factory, conversion):
    path = tmp_path_factory.mktemp("prism") / "p.step"
    rep = conversion.write_step(path, samples=500)
    assert rep.passed, rep.failures
    assert rep.solids == 1 and rep.free_edges == 0
    # every plane is checked: one per input polygon, but for coplanar sides (a comb's teeth)
    assert rep.input_planes_unchecked == 0 and 3 <= rep.input_planes_checked <= conversion.mesh.input.area.size
    assert rep.input_area_rel_error <= 1e-9
    return rep, read_step(path)


@settings(max_examples=24, **SETTINGS)
@given(prisms())
def test_identity_lattice_gives_the_analytic_area_and_volume(tmp_path_factory, case):
    v, faces, area, perimeter, height, seed = case
    mesh = ffd2step.load(v, faces)
    lat = identity_lattice(mesh.bounds, (2, 2, 2), tuple(np.random.default_rng(seed).integers(3, 6, 3)))
    rep, _ = write_and_read(tmp_path_factory, ffd2step.convert(mesh, lat))
    assert rep.area == pytest.approx(2 * area + perimeter * height, rel=1e-9)
    assert rep.volume == pytest.approx(area * height, rel=1e-9)


@settings(max_examples=12, **SETTINGS)
@given(prisms())
def test_random_lattice_volume_matches_a_dense_estimate(tmp_path_factory, case):
    v, faces, _, _, _, seed = case
    mesh = ffd2step.load(v, faces)
    rng = np.random.default_rng(seed)
    lat0 = identity_lattice(mesh.bounds, (2, 2, 2), tuple(rng.integers(3, 6, 3)))
    cp = twist(lat0.control_points, lat0.box, int(rng.integers(0, 3)), float(rng.uniform(-40, 40)))
    lat = Lattice(lat0.degree, lat0.knots, noise(cp, lat0.box, 0.02, int(rng.integers(0, 1000))))
    conversion = ffd2step.convert(mesh, lat)
    assert not conversion.folded
    _, shape = write_and_read(tmp_path_factory, conversion)
    volume = area_volume(shape, eps=1e-10)[1]  # the file's, by OCCT's adaptive integration
    assert volume == pytest.approx(dense_volume(mesh.vertices, _faces_of(mesh, v, faces), lat), rel=1e-6)


def _faces_of(mesh, v, faces):
    """The input polygons, on the cleaned mesh's vertex table (cleaning sorts vertices)."""
    lookup = {tuple(p): i for i, p in enumerate(mesh.vertices.tolist())}
    return [[lookup[tuple(v[i].tolist())] for i in f] for f in faces]
