"""Awkward meshes: each converts to a valid, exact STEP file or is refused
with exit 2 and one line, never a traceback; failures leave no file behind."""

import json

import numpy as np
import pytest
import trimesh
from conftest import SAMPLES, files, run, unit_cube

import ffd2step
from ffd2step.app.conversion import convert_file
from ffd2step.settings import Settings


def write_obj(path, v, faces):
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in v] + ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def convert_ok(tmp_path, mesh_path, **settings):
    """One conversion through the library (what ``ffd2step convert`` runs; the command
    line itself is tests/test_cli.py's): its report as written, and the notes said."""
    out, rep = tmp_path / "out.step", tmp_path / "out.json"
    said = []
    outcome = convert_file(
        mesh_path, out, Settings(**settings), report_path=rep, notify=lambda kind, text: said.append(text)
    )
    assert outcome.code == 0, outcome.error
    report = json.loads(rep.read_text())
    assert report["valid"] and report["verified"]
    assert report["max_deviation"] <= 1e-7 * report["bbox_diagonal"]
    return report, "\n".join(said)


def cube_arrays():
    c = unit_cube()
    return c.vertices.copy(), c.faces.copy()


def test_degenerate_and_duplicate_faces(tmp_path):
    v, f = cube_arrays()
    f = np.concatenate([f, f[:3], f[4:5, ::-1], [[0, 0, 1], [2, 3, 2]]])
    report, _ = convert_ok(tmp_path, write_obj(tmp_path / "m.obj", v, f))
    assert report["solids"] == 1 and report["mesh_repairs"]["dropped_duplicate"] == 4
    assert report["mesh_repairs"]["dropped_degenerate"] == 2


@pytest.mark.parametrize("offset", [(1, 0, 1), (1, 1, 1)])
def test_closed_parts_touching(tmp_path, offset):
    a, b = unit_cube(), unit_cube()
    b.apply_translation(offset)
    m = trimesh.util.concatenate([a, b])
    report, _ = convert_ok(tmp_path, write_obj(tmp_path / "m.obj", m.vertices, m.faces))
    assert report["solids"] == 2


def test_open_mesh_with_hole(tmp_path):
    v, f = cube_arrays()
    report, _ = convert_ok(tmp_path, write_obj(tmp_path / "m.obj", v, f[2:]), deformations=(("twist", "x:20"),))
    assert report["solids"] == 0 and report["shells"] == 1


def test_inconsistent_winding_repaired_and_said(tmp_path):
    v, f = cube_arrays()
    f[[1, 5, 7]] = f[[1, 5, 7], ::-1]
    report, err = convert_ok(tmp_path, write_obj(tmp_path / "m.obj", v, f))
    assert "winding repaired" in err and report["solids"] == 1
    assert report["mesh_repairs"]["repaired_winding"] == 3


def test_several_components(tmp_path):
    parts = []
    for k in range(3):
        c = unit_cube()
        c.apply_translation((2.0 * k, 0.1 * k, 0))
        parts.append(c)
    parts.append(trimesh.creation.icosphere(subdivisions=1).apply_translation((3, 3, 0)))
    m = trimesh.util.concatenate(parts)
    report, _ = convert_ok(tmp_path, write_obj(tmp_path / "m.obj", m.vertices, m.faces), points=(6, 5, 4))
    assert report["solids"] == 4


def test_faces_in_knot_planes(tmp_path):
    m = trimesh.creation.box(extents=(2, 2, 2)).subdivide().subdivide()
    m.apply_translation((1, 1, 1))
    report, _ = convert_ok(
        tmp_path, write_obj(tmp_path / "m.obj", m.vertices, m.faces), deformations=(("noise", "0.03:2"),)
    )
    assert report["solids"] == 1


def test_folded_lattice_is_a_failure_kept_as_invalid(tmp_path):
    """A lattice that folds the mesh over (a control point of the face x = 0 pushed
    through the opposite face): exit 1, the file kept as .invalid.step, the report
    says why (--allow-folded accepts it: tests/test_verification.py)."""
    lat = tmp_path / "fold.json"
    assert run("lattice", SAMPLES / "cube.stl", "-o", lat, "--move", "0,1,1:3,0,0").returncode == 0
    out = tmp_path / "out.step"
    r = run("convert", SAMPLES / "cube.stl", "-o", out, "--lattice", lat, "--report", tmp_path / "r.json")
    assert r.returncode == 1 and "folds the mesh over" in r.stderr and "Traceback" not in r.stderr
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["lattice"]["folded"] is True
    assert files(tmp_path) == ["fold.json", "out.invalid.step", "r.json"]


def test_inner_control_point_folds_only_the_inside_not_a_failure(tmp_path):
    """An inner control point pushed through the box folds only the inside of the
    box: the surface depends on the outer control points alone, so the cube's image
    is the cube itself, not folded, and the conversion succeeds (exit 0)."""
    lat = tmp_path / "inner.json"
    assert run("lattice", SAMPLES / "cube.stl", "-o", lat, "--move", "1,1,1:3,0,0").returncode == 0
    out = tmp_path / "out.step"
    r = run("convert", SAMPLES / "cube.stl", "-o", out, "--lattice", lat, "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    assert "folds the mesh over" not in r.stderr and "Traceback" not in r.stderr
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["lattice"]["folded"] is False and report["verified"] is True
    assert report["checks"]["volume"] == pytest.approx(1.0, rel=1e-12)
    assert files(tmp_path) == ["inner.json", "out.step", "r.json"]


@pytest.mark.parametrize("stage", ["writing", "reading back", "checking"])
def test_failure_at_any_stage_leaves_nothing(tmp_path, monkeypatch, stage):
    """A failure in any stage of ``write_step`` after the temporary file is on disk
    (the STEP writer raising half-way, the reader, the checks) leaves no file."""
    from ffd2step import occ_impl
    from ffd2step.app import api
    from ffd2step.step import text

    reached = []
    original = text.write_step  # a mesh conversion's writer (docs/design.md, "The STEP writer")

    def fail(*a, **k):
        reached.append(stage)
        raise ffd2step.OccError(f"simulated failure {stage}")

    def write_then_fail(core, path, *a, **k):
        original(core, path, *a, **k)  # the temporary file is complete on disk ...
        fail()  # ... and then the stage fails

    if stage == "writing":
        monkeypatch.setattr(text, "write_step", write_then_fail)
    elif stage == "reading back":
        monkeypatch.setattr(occ_impl, "read_step", fail)
    else:
        monkeypatch.setattr(api, "check_shape", fail)
    c = ffd2step.convert(ffd2step.load(unit_cube()))
    with pytest.raises(ffd2step.OccError, match=f"simulated failure {stage}"):
        c.write_step(tmp_path / "x.step")
    assert reached == [stage]
    assert files(tmp_path) == []
