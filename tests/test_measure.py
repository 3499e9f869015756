"""The exact measure (``checks/measure.py``): triangles clipped to knot boxes one at a time,
a route that shares nothing with the pipeline's cutting, so that it can check it."""

import ast
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import random_lattice

from ffd2step import load
from ffd2step.checks import measure
from ffd2step.geometry.lattice import Lattice, identity_lattice


def _area_vectors(corners: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(n, 3) float: twice the vector area of each polygon's first ``counts`` corners."""
    out = np.zeros((len(corners), 3))
    for i in range(1, corners.shape[1] - 1):
        inside = i + 1 < counts
        tri = np.cross(corners[:, i] - corners[:, 0], corners[:, i + 1] - corners[:, 0])
        out[inside] += tri[inside]
    return out


def test_clipping_splits_a_polygon_into_its_two_sides():
    rng = np.random.default_rng(0)
    n = 2000
    corners = np.zeros((n, 9, 3))
    corners[:, :3] = rng.random((n, 3, 3))
    axis = 1
    value = rng.random(n)
    whole = _area_vectors(corners, np.full(n, 3))
    halves = []
    for above in (True, False):
        counts = np.full(n, 3)
        clipped = measure.clip(corners.copy(), counts, axis, value, above)
        assert np.all(counts <= 4)
        inside = np.arange(9) < counts[:, None]
        side = clipped[..., axis] - value[:, None]
        assert np.all(side[inside] >= 0) if above else np.all(side[inside] <= 0)
        halves.append(_area_vectors(clipped, counts))
    assert np.allclose(halves[0] + halves[1], whole, rtol=0, atol=1e-14)


def test_the_pieces_of_a_triangle_tile_it_box_by_box():
    rng = np.random.default_rng(1)
    lat = identity_lattice(np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 1.5]]), (2, 3, 1), (6, 7, 4))
    triangles = rng.random((500, 3, 3)) * np.array([1.0, 2.0, 1.5])
    triangles[:20, :, 0] = lat.breakpoints(0)[2]  # lying in a knot plane: counted once
    triangles[20:40, :, 2] = 1.5  # in the box's last plane
    pieces, spans, source = measure.triangles_in_boxes(triangles, lat)
    area = np.cross(pieces[:, 1] - pieces[:, 0], pieces[:, 2] - pieces[:, 0])
    total = np.zeros((len(triangles), 3))
    np.add.at(total, source, area)
    whole = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    assert np.allclose(total, whole, rtol=0, atol=1e-13)
    for a in range(3):  # each piece inside the knot span it is given
        t = lat.knots[a]
        low, high = t[spans[:, a]], t[spans[:, a] + 1]
        assert np.all(pieces[..., a] >= low[:, None] - 1e-15) and np.all(pieces[..., a] <= high[:, None] + 1e-15)


def _box_mesh(low, high):
    m = trimesh.creation.box(extents=np.subtract(high, low))
    m.apply_translation(np.add(low, high) / 2)
    return m


@pytest.mark.parametrize(
    "low, high", [((0, 0, 0), (0.5, 0.5, 0.5)), ((0.5, 0.5, 0.5), (1, 1, 1)), ((0.2, 0, 0.4), (0.7, 1, 0.9))]
)
def test_faces_on_knot_planes_and_on_the_box_count_once(low, high):
    """A lattice box [0, 1]^3 with a knot plane at 1/2 on each axis."""
    mesh = load(_box_mesh(low, high))
    lat = identity_lattice(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]), (2, 2, 2), (4, 4, 4))
    sides = np.subtract(high, low)
    area, volume = measure.area_volume(mesh, lat)
    assert area == pytest.approx(2 * (sides[0] * sides[1] + sides[1] * sides[2] + sides[0] * sides[2]), rel=1e-14)
    assert volume == pytest.approx(np.prod(sides), rel=1e-14)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_rigid_motion_of_the_lattice_keeps_area_and_volume(seed):
    """R composed with a rotation and a translation: the same measures as R."""
    mesh = load(trimesh.creation.icosphere(subdivisions=2))
    lat = random_lattice(mesh, (2, 3, 2), (5, 6, 4), amplitude=0.05, seed=seed, twist_deg=40)
    rot = trimesh.transformations.random_rotation_matrix(np.random.default_rng(seed).random(3))[:3, :3]
    moved = Lattice(lat.degree, lat.knots, lat.control_points @ rot.T + np.array([3.0, -1.0, 2.0]))
    assert measure.area_volume(mesh, moved) == pytest.approx(measure.area_volume(mesh, lat), rel=1e-13)


def test_the_measure_imports_nothing_of_the_pipeline():
    """Its only helpers: the mesh's own triangles, the lattice, the box clamp, ragged arrays."""
    tree = ast.parse(Path(measure.__file__).read_text())
    used = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level:
            assert node.level == 2, node.module  # from ffd2step's subpackages, none from checks/
            module = node.module.split(".")
            used |= {".".join(module + [a.name]) for a in node.names} if len(module) == 1 else {node.module}
    assert used == {"geometry.polygons", "core.local", "geometry.lattice", "mesh.polygon_mesh"}, used
