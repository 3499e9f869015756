"""CAD parts through the conversion (docs/design.md, "CAD parts"): the library API
(``convert_part``, ``convert_file``) and ``ffd2step convert PART.step``; the refusals
(a knot plane across a loose edge, a degree above 25, the mesh-only options) exit 2 with one
line and leave no file; a failed check keeps the file as ``NAME.invalid.step``."""

import json
import re
from dataclasses import replace

import numpy as np
import pytest
from conftest import ROOT, files, older_style, rectangle_to_circle_step, run

import ffd2step
from ffd2step.app.conversion import convert_file
from ffd2step.errors import DegreeError, GeometryError, InputError, KnotPlaneError
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.settings import Settings

bd = pytest.importorskip("build123d")

#: Points on the deformed faces, relative to the diagonal (docs/design.md, "CAD parts").
POINT_REL = 1e-9


def _part():
    """A filleted plate with a through hole: planes, cylinders, spheres, tori."""
    return bd.fillet(bd.Box(12, 10, 6).edges().group_by(bd.Axis.Z)[-1], 1.5) - bd.Cylinder(2, 6)


@pytest.fixture(scope="module")
def part_step(tmp_path_factory):
    path = tmp_path_factory.mktemp("cad") / "plate.step"
    bd.export_step(_part(), str(path))
    return path


def test_convert_part_api(part_step, tmp_path):
    """``convert_part`` on a STEP file with the default lattice (a Bézier one over the
    part's box) twisted: every face exact, the file valid, closed, one solid, points
    on its faces to 1e-9 of the diagonal."""
    conversion = ffd2step.convert_part(part_step, settings=Settings(deformations=(("twist", "z:30"),)))
    assert conversion.lattice.counts == (3, 3, 3)
    out = tmp_path / "plate.step"
    check = conversion.write_step(out)
    assert files(tmp_path) == ["plate.step"]
    assert check.valid and check.file.free_edges == 0 and check.file.solids == check.input.solids == 1
    assert check.max_deviation < POINT_REL * check.diagonal
    stats = conversion.statistics()
    kinds = stats["faces_by_type"]
    assert {"Plane", "CylindricalSurface"} <= set(kinds)
    assert sum(row["exact"] for row in kinds.values()) == stats["faces"] == sum(check.faces.values())
    assert all(row["split"] == row["pieces"] == row["fitted"] == 0 for row in kinds.values())
    assert 2 <= max(stats["max_degree"]) <= 25


def test_convert_file_report(part_step, tmp_path):
    """``convert_file`` (what the command runs) on a part: the file and its report
    together, the report's faces per surface type and max degree."""
    out, rep = tmp_path / "out.step", tmp_path / "out.json"
    settings = Settings(deformations=(("twist", "z:30"), ("bend", "x:10")))
    outcome = convert_file(part_step, out, settings, report_path=rep)
    assert outcome.code == 0, outcome.error
    assert files(tmp_path) == ["out.json", "out.step"]
    report = json.loads(rep.read_text())
    assert report == outcome.report
    assert report["verified"] and report["valid"] and report["solids"] == report["input_solids"] == 1
    assert report["faces"] == outcome.faces == sum(r["exact"] for r in report["faces_by_type"].values())
    assert report["max_deviation"] < POINT_REL * report["bbox_diagonal"]
    assert report["lattice"] == {"degree": [2, 2, 2], "points": [3, 3, 3]}


@pytest.mark.parametrize("centres", [(-6, 6), (-2, 2)], ids=["apart", "touching the knot plane"])
def test_faces_in_different_knot_boxes(tmp_path, centres):
    """A lattice of two spans along x whose knot plane x = 0 crosses no face: two
    blocks, one in each knot box (apart, or each with a face on the plane, in either
    box); each face composed in its own box, exact."""
    two = bd.Compound([bd.Pos(c, 0, 0) * bd.Box(4, 4, 4) for c in centres])  # two solids, not fused
    lat0 = identity_lattice(np.array([[-8.0, -2.0, -2.0], [8.0, 2.0, 2.0]]), (2, 1, 1), (4, 2, 2))
    assert lat0.breakpoints(0).tolist() == [-8.0, 0.0, 8.0]
    cp = lat0.control_points.copy()
    cp[..., 2] += 0.1 * cp[..., 0] ** 2 / 8  # a bend along x, different in each box
    lattice = Lattice(lat0.degree, lat0.knots, cp)
    conversion = ffd2step.convert_part(two.wrapped, lattice)
    check = conversion.write_step(tmp_path / "two.step")
    assert check.valid and check.file.solids == 2 and check.max_deviation < POINT_REL * check.diagonal


def test_knot_planes_across_faces_split_them(part_step, tmp_path):
    """A B-spline lattice whose knot planes cross the part: its faces split along them
    (tests/test_cad_split.py), every piece exact, the split counted per surface type."""
    conversion = ffd2step.convert_part(
        part_step, settings=Settings(points=(4, 4, 4), shaped=("points",), deformations=(("twist", "z:30"),))
    )
    check = conversion.write_step(tmp_path / "plate.step")
    assert check.valid and check.file.free_edges == 0 and check.file.solids == check.input.solids == 1
    assert check.max_deviation < POINT_REL * check.diagonal
    stats = conversion.statistics()
    assert stats["split"]["faces"] > 0 and stats["faces"] > stats["input"]["faces"]
    assert sum(row["split"] for row in stats["faces_by_type"].values()) == stats["split"]["faces"]


def test_a_loose_edge_across_a_knot_plane_is_refused():
    """What is not split (an edge on no face) a knot plane crosses: refused, naming
    it and the way out (a Bézier lattice), before any work."""
    shape = bd.Compound([_part(), bd.Edge.make_line((-6, 0, 0), (6, 0, 0))])
    with pytest.raises(KnotPlaneError, match=r"an edge on no face crosses a knot plane .* use a Bézier"):
        ffd2step.convert_part(shape.wrapped, settings=Settings(points=(4, 4, 4), shaped=("points",)))


def test_a_part_outside_the_lattice_is_refused(part_step):
    lattice = identity_lattice(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]), (1, 1, 1), (2, 2, 2))
    with pytest.raises(InputError, match="outside the lattice's box"):
        ffd2step.convert_part(part_step, lattice)


def test_a_degree_above_25_is_refused(part_step):
    """Spheres under a degree-5 lattice: 2 n = 30 in v, above Open CASCADE's 25."""
    with pytest.raises(DegreeError, match="above Open CASCADE's degree 25 .* a lattice of degree") as no:
        ffd2step.convert_part(part_step, settings=Settings(degree=(5, 5, 5), points=(6, 6, 6)))
    assert not re.search(r"\((Plane|\w+Surface) ", str(no.value))  # surfaces in words
    k = int(re.search(r"a lattice of degree (\d+) or lower on each axis \(degree (\1) \1 \1\)", str(no.value))[1])
    assert 1 <= k < 5
    ffd2step.convert_part(part_step, settings=Settings(degree=(k, k, k), points=(k + 1,) * 3))  # the degree it names


def test_a_failed_check_keeps_the_file_as_invalid(part_step, tmp_path, monkeypatch):
    """The ``.invalid.step`` rule, as for meshes: nothing under the asked name."""
    from ffd2step.app import cad_conversion

    monkeypatch.setattr(cad_conversion, "part_failures", lambda check, **_: ["a check made to fail"])
    outcome = convert_file(part_step, tmp_path / "out.step", Settings())
    assert outcome.code == 1 and "a check made to fail" in outcome.error and "kept as" in outcome.error
    assert files(tmp_path) == ["out.invalid.step"]


def test_cli_converts_a_part(part_step, tmp_path):
    """``ffd2step convert part.step -o out.step --twist z:30``, and a .brep input."""
    out = tmp_path / "out.step"
    r = run("convert", part_step, "-o", out, "--twist", "z:30")
    assert r.returncode == 0, r.stderr
    assert "faces exact (" in r.stderr and "max degree" in r.stderr and "valid" in r.stderr
    assert files(tmp_path) == ["out.step"]


@pytest.mark.parametrize(
    "options, says",
    [
        (["--degree", "5", "5", "5"], "above Open CASCADE's degree 25"),
        (["--method", "vertex"], "--method applies to meshes only"),
        (["--taper", "z:0"], "the lattice collapses face"),
        (["--approximate", "0"], "the approximation tolerance must be a positive length, not 0.0"),
        (["--approximate", "-1"], "must be a positive length, not -1.0"),
        (["--approximate", "nan"], "must be a positive length, not nan"),
        (["--approximate", "inf"], "must be a positive length, not inf"),
    ],
)
def test_cli_refusals_exit_2_with_one_line(part_step, tmp_path, options, says):
    r = run("convert", part_step, "-o", tmp_path / "out.step", "--twist", "z:30", *options)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ffd2step: error: ") and says in lines[0], r.stderr
    assert files(tmp_path) == []


@pytest.mark.parametrize("rotate", [None, (0.0, 0.0, 30.0)])
def test_a_collapse_is_refused_and_a_strong_taper_is_not(part_step, rotate):
    """A taper to 0 of the part's lattice (its box rotated about z or not: its top
    on the part's top face) takes the area of that face away: refused before the
    work, naming a face; a taper to 0.05 and a twist of 180 degrees keep area
    everywhere: no refusal."""
    base = Settings(rotate=rotate, shaped=("rotate",) if rotate else ())
    with pytest.raises(GeometryError, match=r"the lattice collapses face \d+ near"):
        ffd2step.convert_part(part_step, settings=replace(base, deformations=(("taper", "z:0"),)))
    for kind, text in (("taper", "z:0.05"), ("twist", "z:180")):
        ffd2step.convert_part(part_step, settings=replace(base, deformations=((kind, text),)))


def test_a_part_without_a_solid_is_written_with_a_note(tmp_path):
    """A STEP file of one face (no solid) converts, exit 0, and says it holds no
    solid, on stderr and in the report; a solid part says nothing of the kind."""
    src = tmp_path / "face.step"
    bd.export_step(bd.Face(bd.Wire.make_rect(5, 5)), str(src))
    rep = tmp_path / "face.json"
    r = run("convert", src, "-o", tmp_path / "out.step", "--twist", "z:20", "--report", rep)
    assert r.returncode == 0, r.stderr
    assert "ffd2step: note: the part holds no solid" in r.stderr
    assert any(n.startswith("the part holds no solid") for n in json.loads(rep.read_text())["notes"])
    r = run("convert", _step_of(bd.Box(2, 2, 2), tmp_path / "box.step"), "-o", tmp_path / "b.step")
    assert r.returncode == 0 and "holds no solid" not in r.stderr, r.stderr


def _step_of(part, path):
    bd.export_step(part, str(path))
    return path


def test_brep_input(tmp_path):
    path = tmp_path / "ring.brep"
    bd.export_brep(bd.Torus(6, 2), str(path))
    outcome = convert_file(path, tmp_path / "ring.step", Settings(deformations=(("twist", "z:20"),)))
    assert outcome.code == 0, outcome.error
    # a whole ring has arcs both ways: split along its four u-arcs (for the default integration)
    assert outcome.report["faces_by_type"] == {"ToroidalSurface": {"exact": 4, "split": 1, "pieces": 4, "fitted": 0}}
    assert outcome.report["split"]["along_arcs"] == 1


def test_cli_batch_of_parts(part_step, tmp_path):
    """Parts named one by one in a batch go through the same branch, one JSON line each."""
    brep = tmp_path / "ring.brep"
    bd.export_brep(bd.Torus(6, 2), str(brep))
    out = tmp_path / "out"
    out.mkdir()
    r = run("convert", part_step, brep, "-o", f"{out}/", "-j", "1", "--json", "--twist", "z:20")
    assert r.returncode == 0, r.stderr
    lines = [json.loads(line) for line in r.stdout.splitlines()]
    assert [line["status"] for line in lines] == ["ok", "ok"]
    assert files(out) == ["plate.step", "ring.step"]


def test_cli_batch_of_a_directory_of_parts(part_step, tmp_path):
    """A directory of CAD parts (no mesh in it) converts as a batch; one holding a
    mesh converts its meshes only (the STEP files there may be what it was made into);
    a part's output named as the part is refused, naming it a CAD part."""
    parts, out = tmp_path / "parts", tmp_path / "out"
    parts.mkdir()
    out.mkdir()
    (parts / "plate.step").write_bytes(part_step.read_bytes())
    bd.export_brep(bd.Torus(6, 2), str(parts / "ring.brep"))
    r = run("convert", parts, "-o", f"{out}/", "-j", "1", "--json", "--twist", "z:20")
    assert r.returncode == 0, r.stderr
    assert files(out) == ["plate.step", "ring.step"]
    (parts / "cube.stl").write_bytes((ROOT / "samples" / "cube.stl").read_bytes())
    r = run("convert", parts, "-o", f"{out}/", "-j", "1", "--json")
    assert r.returncode == 0, r.stderr
    assert [json.loads(line)["mesh"] for line in r.stdout.splitlines()] == [str(parts / "cube.stl")]
    assert "2 CAD file(s) left out (plate.step, ring.brep)" in r.stderr, r.stderr
    r = run("convert", parts / "plate.step", "-o", parts / "plate.step")
    assert r.returncode == 2 and "-o names the CAD part this command reads" in r.stderr, r.stderr


def test_a_damaged_part_in_a_batch_is_refused_and_the_others_convert(part_step, tmp_path):
    """A STEP part with entities deleted (which crashes Open CASCADE's reader) is
    refused before it is read, exit 2 alone and "bad input" in a batch, whose other
    parts convert; the table speaks of parts."""
    parts, out = tmp_path / "parts", tmp_path / "out"
    parts.mkdir()
    out.mkdir()
    (parts / "plate.step").write_bytes(part_step.read_bytes())
    lines = part_step.read_text().split("\n")
    data = lines.index("DATA;")
    kept = [s for i, s in enumerate(lines) if not (i > data + 30 and i % 5 == 0 and s[:1] == "#")]
    (parts / "broken.step").write_text("\n".join(kept))
    r = run("convert", parts / "broken.step", "-o", out / "broken.step", "--twist", "z:20")
    assert r.returncode == 2 and "broken.step: the STEP file is damaged: #" in r.stderr, r.stderr
    assert "which the file does not define" in r.stderr and "export it again" in r.stderr
    r = run("convert", parts, "-o", f"{out}/", "-j", "1", "--twist", "z:20")
    assert r.returncode == 2, r.stderr  # one input was bad
    assert files(out) == ["plate.step"]
    assert "1 of 2 parts converted" in r.stderr and "bad input" in r.stderr, r.stderr


def test_verify_a_part(part_step, tmp_path):
    """``ffd2step verify OUT.step --mesh PART.step --lattice L.json``: passes for the
    lattice it was made with; another is named by the file's header before the work
    (tests/test_provenance.py), and a file that does not say is held to it by its
    geometry (exit 1 through the API's failures)."""
    from ffd2step.app.cad_conversion import verify_part_file
    from ffd2step.errors import VerificationError
    from ffd2step.io.lattice_json import read_lattice

    made, other = tmp_path / "made.json", tmp_path / "other.json"
    for path, twist in ((made, "z:20"), (other, "z:25")):
        r = run("lattice", "-o", path, "--box=-7,-6,-4:14,12,8", "--points", "3", "3", "3", "--twist", twist)
        assert r.returncode == 0, r.stderr
    out = tmp_path / "out.step"
    assert convert_file(part_step, out, Settings(lattice=str(made))).code == 0
    r = run("verify", out, "--mesh", part_step, "--lattice", made)
    assert r.returncode == 0 and "OK (" in r.stderr, r.stderr
    with pytest.raises(VerificationError, match="the lattice does not match the one out.step was made from"):
        verify_part_file(out, part_step, read_lattice(other))
    out = older_style(out, tmp_path / "old.step")
    verified = verify_part_file(out, part_step, read_lattice(other))
    check, failures, unit = verified.check, verified.failures, verified.unit
    assert "old.step does not say what it was made from" in verified.notes[0]
    # the face search finds some points near no face: their exact distance to the file
    assert unit == "mm" and check.valid and len(failures) == 2 and "off its face" in failures[0]
    assert "a point sampled on an edge of the part lies" in failures[1] and check.edge_deviation > 1e-3
    assert 0 < check.max_deviation < np.inf and check.far_bound == 0.0
    # another part, more of its points near no face than are measured: a finite
    # lower bound, not "inf off its face"
    corner = tmp_path / "corner.step"
    bd.export_step(bd.Pos(6.5, 5.5, 3.7) * bd.Box(0.2, 0.2, 0.2), str(corner))
    verified = verify_part_file(out, corner, read_lattice(made))
    check, failures = verified.check, verified.failures
    assert check.max_deviation == np.inf and 0 < check.far_bound < np.inf, check
    assert len(failures) == 2 and "lie near none of the file's faces" in failures[0]
    assert "near none of the file's edges" in failures[1]
    assert f"at least {check.far_bound:.3g} off" in failures[0]


def _move_a_pole(step, out, which: str, by: float) -> None:
    """Write ``step`` to ``out`` with one pole of its first edge's 3-D curve
    (``which``: its middle or its last) moved by ``by`` in z: its faces untouched."""
    text = step.read_text()
    edge = re.search(r"EDGE_CURVE\('[^']*',#\d+,#\d+,#(\d+)", text)
    curve = re.search(rf"#{edge.group(1)} = SURFACE_CURVE\('[^']*',#(\d+)", text).group(1)
    poles = re.search(r"\((#\d+(?:,#\d+)*)\)", re.search(rf"#{curve} = ([^;]*);", text).group(1)).group(1)
    poles = poles.split(",")
    pole = poles[len(poles) // 2] if which == "middle" else poles[-1]
    point = re.search(rf"{pole} = CARTESIAN_POINT\('[^']*',\(([^)]*)\)\)", text)
    x, y, z = (float(c) for c in point.group(1).split(","))
    moved = f"{pole} = CARTESIAN_POINT('',({x!r},{y!r},{z + by!r}))"
    out.write_text(text[: point.start()] + moved + text[point.end() :])


@pytest.mark.parametrize("which", ["middle", "end"])
def test_verify_sees_an_edge_curve_moved(part_step, tmp_path, which):
    """An edge's curve moved by 1e-3 (its middle pole, or its end one off its
    vertex) while its faces stay: the points sampled on the faces pass (the reader
    gives the edge a tolerance that covers the move), the points sampled on the
    input's edges through their own curves do not."""
    lattice = tmp_path / "l.json"
    r = run("lattice", "-o", lattice, "--box=-7,-6,-4:14,12,8", "--points", "3", "3", "3", "--twist", "z:30")
    assert r.returncode == 0, r.stderr
    out, moved = tmp_path / "out.step", tmp_path / "moved.step"
    assert convert_file(part_step, out, Settings(lattice=str(lattice))).code == 0
    r = run("verify", out, "--mesh", part_step, "--lattice", lattice)
    assert r.returncode == 0 and "on edges)" in r.stderr, r.stderr
    _move_a_pole(out, moved, which, 1e-3)
    r = run("verify", moved, "--mesh", part_step, "--lattice", lattice)
    assert r.returncode == 1, r.stderr
    assert "a point sampled on an edge of the part lies" in r.stderr and "off its face" not in r.stderr, r.stderr


def test_cli_degree_overflow_refused_then_approximated(tmp_path):
    """A loft from a rectangle to a circle (B-spline faces of degree 7 and 8 in u)
    under the default lattice: refused naming ``--approximate``, exit 2, no file;
    with ``--approximate`` written, its fitted faces named in the report; a mesh
    refuses the option."""
    src = rectangle_to_circle_step(tmp_path / "loft.step")
    out = tmp_path / "out" / "loft.step"
    out.parent.mkdir()
    r = run("convert", src, "-o", out, "--twist", "z:30")
    assert r.returncode == 2 and "above Open CASCADE's degree 25" in r.stderr and "--approximate TOL" in r.stderr
    assert "a lattice of degree 1 or lower on each axis (--degree 1 1 1) keeps them within it" in r.stderr
    assert files(out.parent) == []
    # a lattice file: --degree cannot be combined with it, the degree is the file's to be made with
    lattice = tmp_path / "l.json"
    assert run("lattice", src, "-o", lattice, "--twist", "z:30").returncode == 0
    r = run("convert", src, "-o", out, "--lattice", lattice)
    assert r.returncode == 2 and "(a lattice made with degree 1 1 1) keeps them within it" in r.stderr, r.stderr
    assert "--degree" not in r.stderr and "--approximate TOL" in r.stderr and files(out.parent) == []
    rep = out.parent / "loft.json"
    r = run("convert", src, "-o", out, "--twist", "z:30", "--approximate", "1e-4", "--report", rep)
    assert r.returncode == 0, r.stderr
    assert "3 faces and 0 edges fitted to 0.0001" in r.stderr
    report = json.loads(rep.read_text())
    assert f"{report['faces']} faces, {report['faces'] - 3} exact and 3 fitted (" in r.stderr, r.stderr
    assert report["verified"] and report["valid"] and len(report["fitted"]) == 3
    assert report["faces_by_type"]["BSplineSurface"]["fitted"] == 3
    assert 0 < report["fitted_deviation"] <= 1e-4 and max(report["max_degree"]) <= 25
    r = run("convert", ROOT / "samples" / "bracket.obj", "-o", tmp_path / "b.step", "--approximate", "1e-4")
    assert r.returncode == 2 and "CAD parts only" in r.stderr


def test_info_of_a_part_in_each_format(part_step, tmp_path):
    """``ffd2step info`` reads a part as ``convert`` does: STEP, IGES, BREP; a mesh is
    refused with a line saying what info reads."""
    from OCP.IGESControl import IGESControl_Writer

    shape = _part()
    brep, iges = tmp_path / "plate.brep", tmp_path / "plate.igs"
    bd.export_brep(shape, str(brep))
    writer = IGESControl_Writer("MM", 1)
    writer.AddShape(shape.wrapped)
    writer.ComputeModel()
    assert writer.Write(str(iges))
    said = {}
    for path, unit in ((part_step, "as the file declares"), (iges, "an IGES file"), (brep, "a BREP file has no unit")):
        r = run("info", path)
        assert r.returncode == 0 and unit in r.stdout, r.stdout + r.stderr
        said[path.suffix] = json.loads(run("info", path, "--json").stdout)
    for suffix, data in said.items():
        assert (data["faces"], data["solids"], data["valid"]) == (said[".step"]["faces"], 1, True)
        # names, colours and the header record are read from STEP files only
        assert (data["products"] is None) == (suffix != ".step") and (data["colours"] is None) == (suffix != ".step")
        assert data["volume"] == pytest.approx(shape.volume, rel=1e-6)
    r = run("info", ROOT / "samples" / "cube.stl")
    assert r.returncode == 2 and "a mesh; info describes CAD files" in r.stderr


def test_info_says_products_colours_and_what_a_file_was_made_from(tmp_path):
    """``info`` of a STEP file names its products, counts its coloured solids and
    faces, and says what its header records it was made from: nothing for the part,
    the part's and the lattice's digests for its conversion, the mesh's for a mesh's."""
    from ffd2step.io.provenance import part_digest

    part = _part()
    part.label, part.color = "bracket", bd.Color(0.8, 0.1, 0.1)
    src, out, mesh_out = tmp_path / "bracket.step", tmp_path / "out.step", tmp_path / "cube.step"
    bd.export_step(part, str(src))
    assert run("convert", src, "-o", out, "--twist", "z:20").returncode == 0
    assert run("convert", ROOT / "samples" / "cube.stl", "-o", mesh_out, "--twist", "z:20").returncode == 0
    r = run("info", src)
    assert r.returncode == 0 and '  products "bracket"\n' in r.stdout and "  colours 1 solid(s), 0 face(s)" in r.stdout
    assert "  made from not recorded" in r.stdout, r.stdout
    r = run("info", out)
    digest = part_digest(src)
    assert '  products "bracket"\n' in r.stdout and "  colours 1 solid(s), 0 face(s)" in r.stdout, r.stdout
    assert f"  made from a part {digest[:19]}... (method exact, every face and edge exact), lattice sha256:" in r.stdout
    data = json.loads(run("info", out, "--json").stdout)
    assert data["products"] == ["bracket"] and data["colours"] == {"solids": 1, "faces": 0}
    assert data["made_from"]["part"] == digest and data["made_from"]["unit"] == "mm"
    r = run("info", mesh_out)
    assert "  made from a mesh sha256:" in r.stdout, r.stdout
    assert "(method exact, patches region, frames skew)" in r.stdout, r.stdout
    assert json.loads(run("info", mesh_out, "--json").stdout)["made_from"]["mesh"].startswith("sha256:")


def _sheet_step(path):
    """A STEP file of a planar sheet bounded by a line and a B-spline of degree 5."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeWire
    from OCP.Geom import Geom_BSplineCurve
    from OCP.gp import gp_Pnt
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer
    from OCP.TColgp import TColgp_Array1OfPnt
    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal

    poles = TColgp_Array1OfPnt(1, 6)
    for i, (x, y) in enumerate([(0, 0), (2, 3), (4, 4), (6, 4), (8, 3), (10, 0)], 1):
        poles.SetValue(i, gp_Pnt(x, y, 0))
    knots, mults = TColStd_Array1OfReal(1, 2), TColStd_Array1OfInteger(1, 2)
    for i, t in ((1, 0.0), (2, 1.0)):
        knots.SetValue(i, t)
        mults.SetValue(i, 6)
    curve = BRepBuilderAPI_MakeEdge(Geom_BSplineCurve(poles, knots, mults, 5)).Edge()
    line = BRepBuilderAPI_MakeEdge(gp_Pnt(10, 0, 0), gp_Pnt(0, 0, 0)).Edge()
    face = BRepBuilderAPI_MakeFace(BRepBuilderAPI_MakeWire(curve, line).Wire(), True).Face()
    writer = STEPControl_Writer()
    writer.Transfer(face, STEPControl_AsIs)
    writer.Write(str(path))
    return path


def test_an_edge_fitted_on_its_own_is_held_to_the_tolerance(tmp_path):
    """Under a degree-3 lattice a degree-5 edge's image (degree 45) is fitted while its
    plane's (degree 9) is exact: the edge's points are held to the approximation
    tolerance, in the conversion's check and in ``verify`` (the header records how
    many edges were fitted), the face's to the exact bound; ``info`` says so."""
    from ffd2step.io.provenance import read_provenance

    src, out, lattice = _sheet_step(tmp_path / "sheet.step"), tmp_path / "out.step", tmp_path / "l.json"
    shaped = ("--degree", "3", "3", "3", "--twist", "z:30", "--bend", "x:20")
    assert run("lattice", src, "-o", lattice, *shaped).returncode == 0
    r = run("convert", src, "-o", out, "--lattice", lattice, "--approximate", "1e-5", "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    report = json.loads((tmp_path / "r.json").read_text())
    assert [f.split()[0] for f in report["fitted"]] == ["edge"], report["fitted"]
    checks = report["checks"]
    assert 0 < checks["fitted_deviation"] <= 1e-5 and checks["max_deviation"] <= POINT_REL * checks["diagonal"]
    made_from = read_provenance(out)
    assert made_from.fitted == () and made_from.fitted_edges == 1 and made_from.approximate == 1e-5
    r = run("verify", out, "--mesh", src, "--lattice", lattice)
    assert r.returncode == 0, r.stderr
    r = run("info", out)
    assert "(method exact, 0 face(s) and 1 edge(s) fitted to 1e-05)" in r.stdout, r.stdout


@pytest.mark.parametrize(
    "old, new, says",
    [
        ("part=sha256:", "part=sha512:", "a part sha512:"),  # a digest of another scheme, shown as it is
        ("approximate=1e-05", "approximate=small", "every face and edge exact"),  # a tolerance that is no number
    ],
)
def test_info_shows_a_header_record_it_reads_whatever_it_holds(tmp_path, old, new, says):
    """A record ``info`` reads as valid but odd (another digest scheme, a tolerance
    that is no number) is shown, not a crash."""
    src, out = _sheet_step(tmp_path / "sheet.step"), tmp_path / "out.step"
    r = run("convert", src, "-o", out, "--degree", "3", "3", "3", "--twist", "z:30", "--approximate", "1e-5")
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert old in text
    odd = tmp_path / "odd.step"
    odd.write_text(text.replace(old, new))
    r = run("info", odd)
    assert r.returncode == 0 and says in r.stdout, r.stdout + r.stderr


def test_a_lattice_that_folds_a_part_fails_unless_allowed(tmp_path):
    """As for meshes: a control point of the face x = 0 pushed through the opposite face
    folds the part over (its image intersects itself, which BRepCheck does not see):
    exit 1, the file kept as .invalid.step; ``--allow-folded`` accepts it and says so;
    ``verify`` holds it to the same rule."""
    part = tmp_path / "box.step"
    bd.export_step(bd.Box(10, 8, 6), str(part))
    lat = tmp_path / "fold.json"
    assert run("lattice", part, "-o", lat, "--move", "0,1,1:60,0,0").returncode == 0
    out = tmp_path / "out.step"
    r = run("convert", part, "-o", out, "--lattice", lat)
    assert r.returncode == 1 and "folds the part over" in r.stderr, r.stderr
    assert sorted(files(tmp_path)) == ["box.step", "fold.json", "out.invalid.step"]
    r = run("convert", part, "-o", out, "--lattice", lat, "--allow-folded")
    assert r.returncode == 0 and "folds the part over" in r.stderr, r.stderr
    verify = ["verify", out, "--mesh", part, "--lattice", lat]
    r = run(*verify)
    assert r.returncode == 1 and "folds the part over" in r.stderr, r.stderr
    assert run(*verify, "--allow-folded").returncode == 0
    # the unmoved lattice does not fold it
    assert run("lattice", part, "-o", lat).returncode == 0
    assert run("convert", part, "-o", tmp_path / "plain.step", "--lattice", lat).returncode == 0


def _compsolid(path):
    """Two boxes sharing a face, as one compsolid (general fuse), written as BREP."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepAlgoAPI import BRepAlgoAPI_BuilderAlgo
    from OCP.BRepTools import BRepTools
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS_CompSolid
    from OCP.TopTools import TopTools_ListOfShape

    arguments = TopTools_ListOfShape()
    arguments.Append(bd.Box(10, 10, 10).wrapped)
    arguments.Append((bd.Pos(10, 0, 0) * bd.Box(10, 10, 10)).wrapped)
    fuse = BRepAlgoAPI_BuilderAlgo()
    fuse.SetArguments(arguments)
    fuse.Build()
    out, builder = TopoDS_CompSolid(), BRep_Builder()
    builder.MakeCompSolid(out)
    exp = TopExp_Explorer(fuse.Shape(), TopAbs_SOLID)
    while exp.More():
        builder.Add(out, exp.Current())
        exp.Next()
    BRepTools.Write_s(out, str(path))


@pytest.mark.parametrize("options", [[], ["--twist", "z:20", "--points", "4", "4", "4"]])
def test_a_compsolid_becomes_its_two_solids(tmp_path, options):
    """Two solids sharing a face (a compsolid): two valid closed solids out, each with
    its own copy of the shared face (split along the knot planes that cross it), as
    Open CASCADE's STEP writer writes the input itself (STEP's solids share no face);
    the identity gives the input's faces and volume back."""
    from ffd2step.occ_impl.cad import read_part
    from ffd2step.occ_impl.step import write_step

    part, out, plain = tmp_path / "two.brep", tmp_path / "two.step", tmp_path / "plain.step"
    _compsolid(part)
    r = run("convert", part, "-o", out, *options)
    assert r.returncode == 0, r.stderr
    data = json.loads(run("info", out, "--json").stdout)
    assert data["solids"] == 2 and data["shells"] == 2 and data["valid"] and data["free_edges"] == 0
    write_step(read_part(part), plain, "two")
    faces = out.read_text().count("ADVANCED_FACE(")
    if options:
        assert faces > plain.read_text().count("ADVANCED_FACE(")  # split
        assert data["volume"] == pytest.approx(2000.0, rel=0.05)
    else:
        assert faces == plain.read_text().count("ADVANCED_FACE(") == 12
        assert data["volume"] == pytest.approx(2000.0, rel=1e-9)


def test_a_part_s_progress_comes_in_order_with_its_stages(part_step, tmp_path):
    """``convert_part_file`` reports its stages in order, each at a larger share, the
    check's included (the progress bar's estimate of the time left rests on them)."""
    from ffd2step.app.cad_conversion import convert_part_file

    heard = []
    settings = Settings(deformations=(("twist", "z:30"),))
    outcome = convert_part_file(part_step, tmp_path / "out.step", settings, progress=lambda *a: heard.append(a))
    assert outcome.code == 0
    stages = [s for s, _ in heard]
    assert stages == ["reading the part", "exact deformation", "writing STEP", "checking"]
    shares = [f for _, f in heard]
    assert shares == sorted(shares) and len(set(shares)) == len(shares) and shares[-1] < 1


def test_info_lists_degrees_in_their_order_as_numbers(part_step, tmp_path):
    """The surface degrees of a deformed part (2x2 up to 12x6 and more) are listed by
    their numbers, not as text (where 12x2 came before 2x2)."""
    out = tmp_path / "out.step"
    ffd2step.convert_part(part_step, settings=Settings(deformations=(("twist", "z:30"),))).write_step(out)
    degrees = json.loads(run("info", out, "--json").stdout)["degrees"]
    pairs = [tuple(int(n) for n in key.split("x")) for key in degrees]
    assert pairs == sorted(pairs) and max(pairs)[0] >= 10  # two-digit degrees among them
