"""Real consumers of the output: FreeCAD 0.20 reading the file, build123d
and cadquery using the result in a boolean."""

import json
import subprocess
import sys

import pytest
from conftest import FREECAD_SCALE, freecad, freecad_read, random_lattice, shared_mesh, unit_cube

import ffd2step
from ffd2step.io.lattice_json import write_lattice


@pytest.mark.freecad
@pytest.mark.slow
@pytest.mark.parametrize(
    "name",
    [
        # Peak memory of FreeCAD's check(True), measured alone here (24 GB, 2 cores):
        # cow (5,804 faces) 6.5 GB, fandisk (8,340) 9.2 GB. With the two workers (about
        # 3 GB each) no two of them fit at once, so they are one group, run in turn on
        # one worker and first of all (conftest). The larger closed meshes (homer 13.6 GB,
        # rocker-arm 22 GB, 12.6 pinned to one core, 658 s) are checked by the benchmark
        # (scripts/bench --sections freecad): the suite has to fit in CI's half hour.
        pytest.param("fandisk", marks=pytest.mark.xdist_group(FREECAD_SCALE)),
        pytest.param("cow", marks=pytest.mark.xdist_group(FREECAD_SCALE)),
    ],
)
def test_freecad_opens_closed_meshes(tmp_path, name):
    """Closed public meshes, twisted and with seeded noise: FreeCAD reads one
    solid, isValid, and the volume is ours (both by Open CASCADE's default integration)
    to 1e-9. check(True) raises nothing, except where the input mesh itself crosses
    itself (the cow): then BOPAlgo reports SelfIntersect, as it does for the undeformed
    cow, and ffd2step's own input check has said so."""
    source, path = shared_mesh(name), tmp_path / f"{name}.step"
    freecad()
    mesh = ffd2step.load(source)
    assert mesh.closed.all()
    write_lattice(random_lattice(mesh, amplitude=0.01, seed=1, twist_deg=20), tmp_path / "lattice.json")
    del mesh
    # the conversion in a process of its own: the worker keeps none of it while FreeCAD runs
    cmd = [sys.executable, "-m", "ffd2step", "convert", str(source), "-o", str(path)]
    cmd += ["--lattice", str(tmp_path / "lattice.json"), "--report", str(tmp_path / "r.json"), "--quiet"]
    subprocess.run(cmd, check=True, timeout=3000)
    report = json.loads((tmp_path / "r.json").read_text())
    faces, volume, crossing = report["faces"], report["checks"]["volume"], report["input_self_intersections"]
    got = freecad_read(path, timeout=3000)
    assert got["solids"] == 1 and got["shells"] == 1
    assert got["faces"] == faces
    assert got["valid"] is True
    if crossing:
        assert got["check"].startswith("BOP check found") and "SelfIntersect" in got["check"]
    else:
        assert got["check"] == "ok"
    assert got["volume"] == pytest.approx(volume, rel=1e-9)


@pytest.mark.freecad
def test_freecad_opens_the_cube(tmp_path):
    c = ffd2step.convert(ffd2step.load(unit_cube()))
    path = tmp_path / "cube.step"
    c.write_step(path)
    got = freecad_read(path)
    # the identity lattice: the cube's own 6 planar faces
    assert (got["solids"], got["faces"], got["valid"], got["check"]) == (1, 6, True, "ok")
    assert got["volume"] == pytest.approx(1.0, rel=1e-9)


def deformed_bracket(samples_dir):
    mesh = ffd2step.load(samples_dir / "bracket.obj")
    return ffd2step.convert(mesh, random_lattice(mesh, amplitude=0.01, seed=4, twist_deg=15))


def test_build123d_boolean(samples_dir):
    import build123d as bd

    c = deformed_bracket(samples_dir)
    solid = c.to_build123d()
    assert isinstance(solid, bd.Solid) and solid.is_valid
    vol = solid.volume
    assert vol == pytest.approx(c.area_volume()[1], rel=1e-12)
    box = bd.Box(10, 10, 10).translate(bd.Vector(*c.core.vertex_images.mean(axis=0)))
    cut = solid - box
    assert cut.is_valid and 0 < cut.volume < vol


def test_cadquery_boolean(samples_dir):
    import cadquery as cq

    c = deformed_bracket(samples_dir)
    solid = c.to_cadquery()
    assert isinstance(solid, cq.Solid) and solid.isValid()
    centre = cq.Vector(*c.core.vertex_images.mean(axis=0).tolist())
    box = cq.Solid.makeBox(10, 10, 10, pnt=centre)
    fused = solid.fuse(box)
    assert fused.isValid() and fused.Volume() > solid.Volume()


@pytest.mark.freecad
def test_freecad_import_insert_labels_the_product(tmp_path, samples_dir):
    c = ffd2step.convert(
        ffd2step.load(samples_dir / "bracket.obj"), random_lattice(ffd2step.load(samples_dir / "bracket.obj"), seed=2)
    )
    path = tmp_path / "bracket.step"
    c.write_step(path, name="Bracket 42")
    got = freecad_read(path, check=False, insert=True)
    assert got["objects"] == ["Bracket 42"]


@pytest.mark.slow
@pytest.mark.freecad
def test_freecad_open_mesh_is_shells_and_two_cubes_two_solids(tmp_path):
    import trimesh

    for name in ("beetle", "teapot"):
        mesh = ffd2step.load(shared_mesh(name))
        c = ffd2step.convert(mesh, random_lattice(mesh, amplitude=0.01, seed=3))
        c.write_step(tmp_path / f"{name}.step", samples=500)
        got = freecad_read(tmp_path / f"{name}.step", check=False)
        assert got["solids"] == 0 and got["shells"] == len(mesh.closed) and got["valid"], name
    a, b = unit_cube(), unit_cube()
    b.apply_translation((2.0, 0.0, 0.0))
    c = ffd2step.convert(trimesh.util.concatenate([a, b]), points=(5, 4, 4))
    c.write_step(tmp_path / "two.step")
    got = freecad_read(tmp_path / "two.step")
    assert (got["solids"], got["valid"], got["check"]) == (2, True, "ok")
    assert got["volume"] == pytest.approx(2.0, rel=1e-9)


def test_build123d_and_cadquery_read_our_files(tmp_path, samples_dir):
    """Each library's own STEP import gives the same counts and volume."""
    import build123d as bd
    import cadquery as cq

    c = deformed_bracket(samples_dir)
    path = tmp_path / "bracket.step"
    rep = c.write_step(path)
    b = bd.import_step(str(path))
    assert len(b.faces()) == rep.faces and len(b.solids()) == 1
    assert b.volume == pytest.approx(rep.volume, rel=1e-9)
    q = cq.importers.importStep(str(path))
    assert len(q.faces().vals()) == rep.faces and len(q.solids().vals()) == 1
    assert q.val().Volume() == pytest.approx(rep.volume, rel=1e-9)


def test_gmsh_meshes_our_file(tmp_path, samples_dir):
    gmsh = pytest.importorskip("gmsh", reason="gmsh is a test extra (pip install gmsh)")
    c = deformed_bracket(samples_dir)
    path = tmp_path / "bracket.step"
    rep = c.write_step(path)
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.importShapes(str(path))
        gmsh.model.occ.synchronize()
        assert len(gmsh.model.getEntities(2)) == rep.faces
        assert len(gmsh.model.getEntities(3)) == 1
        gmsh.option.setNumber("Mesh.MeshSizeMax", 5.0)
        gmsh.model.mesh.generate(2)
        nodes = gmsh.model.mesh.getNodes()[0]
        assert len(nodes) > rep.faces
    finally:
        gmsh.finalize()
