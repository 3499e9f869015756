"""Polygons in: formats, polygons kept or split, repairs counted."""

import numpy as np
import pytest
import trimesh
from conftest import shared_mesh, unit_cube

from ffd2step import load
from ffd2step.errors import InputError


@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "off", "glb"])
def test_formats(tmp_path, ext):
    path = tmp_path / f"cube.{ext}"
    unit_cube().export(path)
    m = load(path)
    assert m.polygon_count == 12 and m.closed.all()
    assert len(np.unique(m.indices)) == 8


def test_obj_quads_stay_polygons(tmp_path):
    p = tmp_path / "q.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0.5\nv 2 1 0\nf 1 2 3 4\nf 2 5 6 3\n")
    m = load(p)
    # the first quad is planar and convex: kept; the second is not planar: split
    assert m.polygon_count == 3
    assert m.report.split_polygons == 1


def test_suzanne_quads():
    m = load(shared_mesh("suzanne"))
    assert m.report.split_polygons > 0
    assert np.any(np.diff(m.offsets) == 4)  # planar quads kept


def test_non_convex_polygon_is_split(tmp_path):
    p = tmp_path / "l.obj"
    p.write_text("v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nf 1 2 3 4 5 6\n")
    m = load(p)
    assert m.report.split_polygons == 1 and m.polygon_count == 4
    area = (
        0.5
        * np.linalg.norm(
            np.cross(*np.swapaxes(m.vertices[m.triangles()][:, 1:] - m.vertices[m.triangles()][:, :1], 0, 1)), axis=1
        ).sum()
    )
    assert area == pytest.approx(3.0)


def test_repairs_are_counted():
    c = unit_cube()
    v = np.concatenate([c.vertices, c.vertices[:1]])  # a duplicate vertex
    f = np.concatenate([c.faces, c.faces[:2], [[0, 0, 1]], [[0, 8, 1]]])  # duplicate faces, degenerate ones
    m = load(v, f)
    assert m.polygon_count == 12 and m.closed.all()
    assert m.report.dropped_duplicate == 2
    assert m.report.dropped_degenerate == 2
    assert m.report.merged_vertices == 1


def test_winding_repaired_and_outward():
    c = unit_cube()
    f = c.faces.copy()
    f[3] = f[3][::-1]
    m = load(c.vertices, f)
    assert m.report.repaired_winding == 1 and m.closed.all()
    inward = load(c.vertices, c.faces[:, ::-1])
    assert inward.report.flipped_components == 1
    vol = trimesh.Trimesh(inward.vertices, inward.triangles()).volume
    assert vol == pytest.approx(1.0)


@pytest.mark.parametrize(
    "content, message",
    [
        ("", "empty"),
        ("v 0 0 0\n", "no faces"),
        ("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "NaN"),
        ("v 0 0\nf 1 2 3\n", "parse"),
    ],
)
def test_bad_files(tmp_path, content, message):
    p = tmp_path / "bad.obj"
    p.write_text(content)
    with pytest.raises(InputError, match=message):
        load(p)


def test_missing_and_unknown(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load(tmp_path / "nope.stl")
    (tmp_path / "x.xyz").write_text("1 2 3")
    with pytest.raises(InputError, match="unknown mesh format"):
        load(tmp_path / "x.xyz")


def test_self_intersections_of_the_input():
    """The cow crosses itself (71 pairs of triangles), which is why FreeCAD's
    check(True) reports BOPAlgo SelfIntersect for it even under the identity lattice;
    the other closed public meshes do not."""
    from ffd2step.intersections import self_intersections

    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, -0.5], [0.3, 0.2, 0.5], [0.2, 0.3, 0.5]], float)
    assert self_intersections(v, np.array([[0, 1, 2], [3, 4, 5]])).tolist() == [[0, 1]]
    v[3:, 2] += 0.6  # moved clear of the first triangle
    assert len(self_intersections(v, np.array([[0, 1, 2], [3, 4, 5]]))) == 0
    sphere = trimesh.creation.icosphere(3)
    assert len(self_intersections(sphere.vertices, sphere.faces)) == 0
    expected = {"cow": 71, "fandisk": 0, "homer": 0, "rocker-arm": 0}
    for name, count in expected.items():
        mesh = load(shared_mesh(name))
        assert len(self_intersections(mesh.vertices, mesh.triangles())) == count, name
