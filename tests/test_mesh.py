"""Polygons in: formats, polygons kept or split, repairs counted."""

import numpy as np
import pytest
import trimesh
from conftest import SAMPLES, shared_mesh, unit_cube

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
    from ffd2step.geometry.intersections import self_intersections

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


def test_edges_shorter_than_open_cascade_holds_are_joined():
    """A cube with a vertex 5e-8 from a corner on one of its edges, splitting the two
    triangles beside that edge (an edge Open CASCADE's reader would collapse):
    cleaning joins the two into their centroid, counts it, and drops the two
    triangles it flattens; the cube is closed with its 8 corners again."""
    cube = unit_cube()
    faces = [list(f) for f in cube.faces]
    i1 = next(i for i, f in enumerate(faces) if 0 in f)
    f1 = np.roll(faces[i1], -faces[i1].index(0)).tolist()  # (0, a, b)
    a, b = f1[1], f1[2]
    i2 = next(i for i, f in enumerate(faces) if a in f and 0 in f and i != i1)
    f2 = np.roll(faces[i2], -faces[i2].index(a)).tolist()  # (a, 0, c)
    c = f2[2]
    d = cube.vertices[a] - cube.vertices[0]
    v = np.vstack([cube.vertices, cube.vertices[0] + 5e-8 * d / np.linalg.norm(d)])
    p = len(v) - 1
    rest = [f for i, f in enumerate(faces) if i not in (i1, i2)]
    m = load(v, rest + [[0, p, b], [p, a, b], [a, p, c], [p, 0, c]])
    assert m.report.merged_vertices == 1 and m.report.dropped_degenerate == 2
    assert m.polygon_count == 12 and m.closed.all()
    used = np.unique(m.indices)
    assert len(used) == 8
    joined = m.vertices[used][np.argmin(np.linalg.norm(m.vertices[used] - cube.vertices[0], axis=1))]
    assert np.linalg.norm(joined - cube.vertices[0]) == pytest.approx(2.5e-8, rel=1e-6)
    assert np.sum(joined == cube.vertices[0]) == 2  # the coordinates the two share stay exact


def test_join_short_edges_keeps_fixed_vertices_and_shared_coordinates():
    from ffd2step.geometry import polygons as pg

    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1e-9, 0], [1, 1e-9, 1e-9], [0, 1, 0]], float)
    idx, off = pg.from_lists([[0, 1, 2, 3, 4]])
    out, idx2, joined = pg.join_short_edges(v, idx, off, 1e-8)
    assert joined == 2 and np.all(idx2[1:4] == 1)
    assert out[1][0] == 1.0  # all share x = 1: kept exactly
    assert out[1][1] == pytest.approx(2e-9 / 3) and out[1][2] == pytest.approx(1e-9 / 3)
    out, idx2, joined = pg.join_short_edges(v, idx, off, 1e-8, fixed=2)
    assert joined == 2 and np.array_equal(out[1], v[1])  # vertex 1 is fixed: the cluster stays there


def test_stl_is_read_as_trimesh_reads_it_without_importing_it(tmp_path):
    """Binary and one-solid ASCII STL are parsed here (no trimesh import: half a second
    of start-up), to the very arrays trimesh gives; several solids go to trimesh."""
    import subprocess
    import sys

    from ffd2step.io.meshes import read_mesh

    m = trimesh.creation.icosphere(2)
    m.apply_translation([1000.123456789, -3.5e-7, 12])
    binary, ascii_, two = tmp_path / "b.stl", tmp_path / "a.stl", tmp_path / "two.stl"
    binary.write_bytes(trimesh.exchange.stl.export_stl(m))
    text = trimesh.exchange.stl.export_stl_ascii(m)
    ascii_.write_text(text)
    two.write_text(text + "\n" + text.replace("solid", "solid second", 1))
    for path in (binary, ascii_, two, SAMPLES / "cube.stl"):
        theirs = trimesh.load(str(path), process=False, force="mesh")
        v, idx, off = read_mesh(path)
        assert np.array_equal(v, theirs.vertices) and np.array_equal(idx.reshape(-1, 3), theirs.faces)
        assert np.array_equal(off, 3 * np.arange(len(theirs.faces) + 1))
    probe = (
        "import sys; from ffd2step.io.meshes import read_mesh; read_mesh(sys.argv[1]); print('trimesh' in sys.modules)"
    )
    for path in (binary, ascii_):
        out = subprocess.run([sys.executable, "-c", probe, str(path)], capture_output=True, text=True, check=True)
        assert out.stdout.strip() == "False"
    bad = tmp_path / "bad.stl"
    bad.write_text("solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 zero\n  endloop\n endfacet\nendsolid x\n")
    with pytest.raises(InputError, match="cannot read the mesh"):
        read_mesh(bad)
