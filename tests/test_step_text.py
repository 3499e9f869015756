"""The STEP text writer (:mod:`ffd2step.step.text`) against Open CASCADE's B-rep and
writer (docs/design.md, "The STEP writer"), as invariants: the file it writes, read
back by Open CASCADE, is the same B-rep as Open CASCADE's file read back (the same
counts, the same surfaces bit for bit, face by face) and passes the read-back checks;
it is the same from run to run, and writing it imports no Open CASCADE."""

from __future__ import annotations

import ast
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from conftest import ROOT, SAMPLES, random_lattice, shared_mesh
from OCP.BRep import BRep_Tool
from OCP.TopAbs import TopAbs_EDGE, TopAbs_SHELL, TopAbs_SOLID, TopAbs_VERTEX
from OCP.TopoDS import TopoDS

import ffd2step
from ffd2step.checks.verify import check_shape
from ffd2step.occ_impl import faces_of, read_step, write_step
from ffd2step.occ_impl.inspection import shape_map
from ffd2step.settings import Schema, Unit
from ffd2step.step import text
from ffd2step.step.text import step_text

#: (mesh, patch mode, method): the samples under every method the writer takes, and
#: fandisk (slow) in both patch modes.
CASES = [
    (name, patches, method)
    for name in ("bracket.obj", "cube.stl", "sphere.stl")
    for patches, method in (("region", "exact"), ("box", "exact"), ("region", "vertex"), ("region", "uniform"))
] + [("fandisk", "region", "exact"), ("fandisk", "box", "exact")]


def _mesh(name: str):
    return ffd2step.load(shared_mesh(name) if name == "fandisk" else SAMPLES / name)


def _lattice(mesh):
    """The noisy lattice of ``scripts/fingerprints.py``: degree 2, 4x5x4, 3% noise."""
    return random_lattice(mesh, counts=(4, 5, 4), amplitude=0.03, seed=7)


def counts(shape) -> dict:
    """The shape's faces, edges, vertices, shells and solids."""
    kinds = {"edges": TopAbs_EDGE, "vertices": TopAbs_VERTEX, "shells": TopAbs_SHELL, "solids": TopAbs_SOLID}
    return {"faces": len(faces_of(shape)), **{k: shape_map(shape, v).Extent() for k, v in kinds.items()}}


def surface_data(face) -> tuple:
    """A face's B-spline surface: degrees, knots and multiplicities, poles (nu, nv, 3)."""
    s = BRep_Tool.Surface_s(face)
    poles = np.array([[s.Pole(i, j).Coord() for j in range(1, s.NbVPoles() + 1)] for i in range(1, s.NbUPoles() + 1)])
    uk = [(s.UKnot(i), s.UMultiplicity(i)) for i in range(1, s.NbUKnots() + 1)]
    vk = [(s.VKnot(i), s.VMultiplicity(i)) for i in range(1, s.NbVKnots() + 1)]
    return s.UDegree(), s.VDegree(), uk, vk, poles


def edge_data(shape) -> list[np.ndarray]:
    """Every edge's curve poles (n, 3) and every vertex's point (1, 3), in the
    shape's map order (faces, wires, edges)."""
    edges, vertices = shape_map(shape, TopAbs_EDGE), shape_map(shape, TopAbs_VERTEX)
    out = []
    for k in range(1, edges.Extent() + 1):
        c = BRep_Tool.Curve_s(TopoDS.Edge_s(edges.FindKey(k)), 0.0, 0.0)
        out.append(np.array([c.Pole(i).Coord() for i in range(1, c.NbPoles() + 1)]))
    out += [
        np.array([BRep_Tool.Pnt_s(TopoDS.Vertex_s(vertices.FindKey(k))).Coord()])
        for k in range(1, vertices.Extent() + 1)
    ]
    return out


def _conversion(name, patches, method):
    mesh = _mesh(name)
    return ffd2step.convert(mesh, _lattice(mesh), patches=patches, method=method, levels=1)


@pytest.mark.parametrize(
    "name, patches, method",
    [pytest.param(*c, marks=pytest.mark.slow) if c[0] == "fandisk" else c for c in CASES],
)
def test_the_text_is_open_cascades_b_rep(tmp_path, name, patches, method):
    """Read back, the text writer's file and Open CASCADE's have the same counts and
    the same surfaces, poles and knots bit for bit, face by face in file order (both
    the core's, in :meth:`CoreResult.shape_face_order`), and the same edge poles and
    vertices bit for bit (both from :func:`.topology.edge_pieces`, split edges too);
    the text's passes the checks."""
    c = _conversion(name, patches, method)
    ours, theirs = tmp_path / "text.step", tmp_path / "occ.step"
    text.write_step(c.core, ours, c.name)
    write_step(c.shape, theirs, c.name)
    got, want = read_step(ours), read_step(theirs)
    assert counts(got) == counts(want) == counts(c.shape)
    order = c.core.shape_face_order()
    for k, (a, b) in enumerate(zip(faces_of(got), faces_of(want), strict=True)):
        sa, sb = surface_data(a), surface_data(b)
        assert sa[:4] == sb[:4], k
        assert np.array_equal(sa[4], sb[4]), k
        g = int(c.core.faces.face_group[order[k]])
        assert np.array_equal(sa[4], c.core.surfaces.poles[g]), k
    if (patches, method) == ("region", "exact"):  # segments across knot lines: split edges compared too
        assert counts(got)["edges"] > c.core.edges.count
    ours_edges, theirs_edges = edge_data(got), edge_data(want)
    assert len(ours_edges) == len(theirs_edges)
    assert all(np.array_equal(a, b) for a, b in zip(ours_edges, theirs_edges))
    report = check_shape(got, c.mesh, c.lattice, method=method, core=c.core, samples=200)
    assert report.passed, report.failures
    assert report.valid and report.free_edges == 0


def _two_bodies_and_a_void() -> trimesh.Trimesh:
    """A box with a cavity, and an open box beside it: a solid with a void and a shell."""
    cavity = trimesh.creation.box((0.4, 0.4, 0.4))
    cavity.invert()
    open_box = trimesh.creation.box((1.0, 1.0, 1.0))
    open_box.apply_translation((3.0, 0.0, 0.0))
    open_box.update_faces(np.arange(len(open_box.faces))[2:])
    return trimesh.util.concatenate([trimesh.creation.box((2.0, 2.0, 2.0)), cavity, open_box])


def test_voids_shells_and_assemblies(tmp_path):
    """A solid with a void beside an open shell (a compound: an assembly of two
    products, as Open CASCADE writes it) reads back as Open CASCADE's file does,
    with the same volume and area, bit for bit."""
    from ffd2step.occ_impl import area_volume

    mesh = ffd2step.load(_two_bodies_and_a_void())
    c = ffd2step.convert(mesh, random_lattice(mesh, counts=(3, 3, 3), amplitude=0.02, seed=3), name="parts")
    assert (c.built.solids, c.built.shells, c.built.voids) == (1, 3, 1)
    ours, theirs = tmp_path / "text.step", tmp_path / "occ.step"
    text.write_step(c.core, ours, c.name)
    write_step(c.shape, theirs, c.name)
    got, want = read_step(ours), read_step(theirs)
    assert counts(got) == counts(want)
    assert area_volume(got) == area_volume(want)
    assert "BREP_WITH_VOIDS" in ours.read_text() and "NEXT_ASSEMBLY_USAGE_OCCURRENCE('2'" in ours.read_text()
    from ffd2step.occ_impl.step import product_names

    assert product_names(ours) == product_names(theirs) == ["parts"] * 3


@pytest.mark.parametrize("schema", list(Schema))
@pytest.mark.parametrize("unit", list(Unit))
def test_schema_unit_and_header(tmp_path, schema, unit):
    """The schema and unit read back as Open CASCADE's file's; the header holds the
    file name, the fixed timestamp, ffd2step and the provenance strings."""
    from ffd2step.io.provenance import read_provenance
    from ffd2step.occ_impl import area_volume
    from ffd2step.occ_impl.step import _parsed, file_unit

    c = ffd2step.convert(_mesh("cube.stl"), name="cube")
    made = c.provenance(unit)
    ours, theirs = tmp_path / "ours.step", tmp_path / "theirs.step"
    text.write_step(c.core, ours, "cube", schema, unit, file_name="x.step", descriptions=made.descriptions())
    write_step(c.shape, theirs, "cube", schema, unit, file_name="x.step", descriptions=made.descriptions())
    for path in (ours, theirs):
        assert file_unit(_parsed(path), path) is unit
        assert read_provenance(path) == made
    head = ours.read_text().split("DATA;")[0]
    assert f"FILE_NAME('x.step','{text.TIMESTAMP}'" in head and f"'ffd2step {ffd2step.__version__}'" in head
    assert text.SCHEMAS[schema][0] in head
    got, want = read_step(ours, Unit.MM), read_step(theirs, Unit.MM)  # scaled from the file's unit alike
    assert counts(got) == counts(want)
    assert area_volume(got) == area_volume(want)


def test_reals_round_trip_and_names_are_quoted():
    """Every real is written as Open CASCADE's writer is told to (REAL_FORMAT, 17
    significant digits, and REAL_FORMAT_OUTSIDE for 0 and magnitudes out of its
    range); 0 and every real in the range parse back to the same double; a name's
    apostrophe is doubled."""
    lo, hi = text.REAL_FORMAT_RANGE
    inside = [0.0, -0.0, 1.0, 0.1, -1 / 3, 123456.789, -2.5e-7, 1e-99, 9.999999999999999e99, np.nextafter(1.0, 2.0)]
    for x in [*inside, 1e-300, 5e-324, 1.7976931348623157e308]:
        s = text.real(x)
        assert s == ((text.REAL_FORMAT if lo <= abs(x) < hi else text.REAL_FORMAT_OUTSIDE) % x)
        if x in inside:
            assert float(s) == x and np.signbit(float(s)) == np.signbit(x), s
    rows = text._rows("#%d = P(%.16E,%.16E);\n", np.array([1, 2]), np.array([[0.0, 0.1], [1e-300, -0.0]]))
    assert rows == f"#1 = P({text.real(0.0)},{text.real(0.1)});\n#2 = P({text.real(1e-300)},{text.real(-0.0)});\n"
    assert text._string("it's") == "'it''s'"


def test_the_same_core_gives_the_same_bytes_without_open_cascade(tmp_path):
    """The text written in a process that never imports OCP (the core run directly)
    is the text written here, byte for byte."""
    mesh = _mesh("bracket.obj")
    lattice = _lattice(mesh)
    from ffd2step.core import pipeline
    from ffd2step.core.local import lattice_over, run_tolerances

    lengths = run_tolerances(mesh, lattice)
    core = pipeline.run(mesh, lattice_over(mesh, lattice, lengths).lattice, "skew", "region", lengths)
    here = step_text(core, "bracket", file_name="b.step")
    assert here == step_text(core, "bracket", file_name="b.step")
    code = (
        "import sys\n"
        "from ffd2step.mesh.clean import load\n"
        "from ffd2step.core import pipeline\n"
        "from ffd2step.core.local import lattice_over, run_tolerances\n"
        "from ffd2step.step import text\n"
        "sys.path.insert(0, sys.argv[3])\n"
        "from conftest import random_lattice\n"
        "mesh = load(sys.argv[1])\n"
        "lattice = random_lattice(mesh, counts=(4, 5, 4), amplitude=0.03, seed=7)\n"
        "lengths = run_tolerances(mesh, lattice)\n"
        "core = pipeline.run(mesh, lattice_over(mesh, lattice, lengths).lattice, 'skew', 'region', lengths)\n"
        "text.write_step(core, sys.argv[2], 'bracket', file_name='b.step')\n"
        "assert 'OCP' not in sys.modules, sorted(m for m in sys.modules if m.startswith('OCP'))\n"
    )
    out = tmp_path / "b.step"
    subprocess.run(
        [sys.executable, "-c", code, str(SAMPLES / "bracket.obj"), str(out), str(ROOT / "tests")],
        check=True,
        cwd=tmp_path,
    )
    assert out.read_text() == here


def test_the_step_layer_imports_no_open_cascade():
    """No module of ``ffd2step.step`` imports OCP, directly or through what it imports
    (the layers before it import none: tests/test_layout.py)."""
    for path in (ROOT / "ffd2step" / "step").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                assert not [a for a in node.names if a.name.split(".")[0] == "OCP"], path
            elif isinstance(node, ast.ImportFrom):
                assert (node.module or "").split(".")[0] != "OCP", path
    code = "import sys\nimport ffd2step.step.text\nprint('OCP' in sys.modules)\n"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "False\n"
