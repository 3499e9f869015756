"""Verification by geometry against the input, and files that say how they were made.

``verify`` needs no options: the file's header records what it was made from, and
every check starts from the mesh as read, the lattice and the file's geometry, not
from the converter's face order, face count or regions (docs/design.md,
"Verification")."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from conftest import SAMPLES, random_lattice, unit_cube

import ffd2step
from ffd2step.app.edits import apply_all, parse
from ffd2step.checks.input_planes import input_planes, plane_distance
from ffd2step.checks.preimage import invert, preimage_planes
from ffd2step.checks.verify import check_shape
from ffd2step.cli import commands
from ffd2step.geometry.box_frame import rotation_frame
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.io.lattice_json import read_lattice, write_lattice
from ffd2step.io.provenance import Provenance, header_descriptions, lattice_digest, mesh_digest, read_provenance
from ffd2step.occ_impl import read_step, write_step

BRACKET = SAMPLES / "bracket.obj"
CUBE = SAMPLES / "cube.stl"


def bracket(tmp_path, patches="region", method="exact", levels=2):
    mesh = ffd2step.load(BRACKET)
    lat = apply_all(ffd2step.default_lattice(mesh, (2, 2, 2), (5, 5, 5)), [parse("twist", "z:30")])
    write_lattice(lat, tmp_path / "lat.json")
    c = ffd2step.convert(mesh, lat, patches=patches, method=method, levels=levels)
    out = tmp_path / f"bracket-{patches}-{method}.step"
    c.write_step(out, samples=300)
    return c, out, read_lattice(tmp_path / "lat.json")


def occ_descriptions(path) -> list[str]:
    """The header's description strings as Open CASCADE's reader parses them."""
    from OCP.APIHeaderSection import APIHeaderSection_MakeHeader
    from OCP.STEPControl import STEPControl_Reader

    reader = STEPControl_Reader()
    reader.ReadFile(str(path))
    header = APIHeaderSection_MakeHeader(reader.StepModel())
    return [header.DescriptionValue(i).ToCString() for i in range(1, header.NbDescription() + 1)]


# --- the header ------------------------------------------------------------------


@pytest.mark.parametrize(
    "patches, method, levels", [("region", "exact", 0), ("box", "exact", 0), ("region", "uniform", 1)]
)
def test_header_round_trip(tmp_path, patches, method, levels):
    c, out, lat = bracket(tmp_path, patches, method, levels)
    got = read_provenance(out)
    raw = c.mesh.raw
    assert got == Provenance(
        version=ffd2step.__version__,
        method=method,
        levels=levels if method == "uniform" else None,
        patches=patches if method == "exact" else "none",
        frames="skew" if method == "exact" else "none",
        mesh=mesh_digest(raw.vertices, raw.indices, raw.offsets),
        lattice=lattice_digest(lat),
        unit="mm",
    )
    # the text reader and Open CASCADE's agree on the strings
    assert header_descriptions(out.read_text()) == occ_descriptions(out) == got.descriptions()
    # the lattice file's round trip keeps the digest; another lattice changes it
    assert lattice_digest(lat) == lattice_digest(c.user_lattice)
    moved = lat.control_points.copy()
    moved[1, 1, 1, 0] += 1e-12
    assert lattice_digest(Lattice(lat.degree, lat.knots, moved)) != lattice_digest(lat)


def test_digests_see_the_arrays_as_read():
    mesh = ffd2step.load(BRACKET)
    raw = mesh.raw
    digest = mesh_digest(raw.vertices, raw.indices, raw.offsets)
    assert digest == mesh_digest(raw.vertices.copy(), raw.indices, raw.offsets)
    # the same polygons from another first corner: the same cleaned mesh, another file
    shifted = raw.indices.copy()
    a, b = raw.offsets[0], raw.offsets[1]
    shifted[a:b] = np.roll(shifted[a:b], 1)
    assert mesh_digest(raw.vertices, shifted, raw.offsets) != digest
    assert lattice_digest(identity_lattice(mesh.bounds)) == lattice_digest(identity_lattice(mesh.bounds))
    zero = identity_lattice(np.array([[-1.0, -1, -1], [1, 1, 1]]))
    signed = Lattice(zero.degree, zero.knots, np.where(zero.control_points == 0, -0.0, zero.control_points))
    assert lattice_digest(signed) == lattice_digest(zero)


# --- verify with no options ---------------------------------------------------------


@pytest.mark.parametrize("patches", ["box", "region"])
def test_verify_needs_no_options(tmp_path, patches):
    """A box-mode file failed a verify without --patches box (58 faces read back, 26 written)."""
    c, out, lat = bracket(tmp_path, patches)
    rep, _ = ffd2step.verify_file(out, BRACKET, lat, samples=500)
    assert rep.passed, rep.failures
    assert rep.provenance["patches"] == patches and rep.notes == []
    assert rep.input_planes_checked == 12 and rep.input_area_rel_error < 1e-12
    assert rep.input_volume == pytest.approx(rep.volume, rel=1e-12)
    assert rep.max_deviation <= 1e-10 * rep.bbox_diagonal
    args = ["verify", str(out), "--mesh", str(BRACKET), "--lattice", str(tmp_path / "lat.json"), "--quiet"]
    assert commands.main(args) == 0


@pytest.mark.parametrize("unit", ["m", "in"])
def test_a_gltf_file_verifies_in_the_unit_it_was_converted_in(tmp_path, unit):
    """Before: verify read the mesh in millimetres whatever the file's unit, so a glTF
    part (metres, converted to the unit asked for) converted with --unit m did not
    match its own digest."""
    glb = tmp_path / "part.glb"
    trimesh.creation.box(extents=(0.02, 0.03, 0.04)).export(glb)
    lat = tmp_path / "lat.json"
    assert commands.main(["lattice", str(glb), "-o", str(lat), "--unit", unit, "--twist", "z:20", "--quiet"]) == 0
    out = tmp_path / "part.step"
    assert commands.main(["convert", str(glb), "-o", str(out), "--unit", unit, "--lattice", str(lat), "--quiet"]) == 0
    assert read_provenance(out).unit == unit
    report = tmp_path / "r.json"
    check = ["verify", str(out), "--mesh", str(glb), "--lattice", str(lat), "--quiet"]
    assert commands.main([*check, "--report", str(report)]) == 0
    data = json.loads(report.read_text())
    assert data["passed"] and data["unit"] == unit and data["provenance"]["unit"] == unit
    # read in another unit the mesh is another mesh: said, not checked
    assert commands.main([*check, "--unit", "mm"]) == 1


def test_old_options_are_accepted_with_a_note(tmp_path, capsys):
    c, out, lat = bracket(tmp_path, "box")
    args = ["verify", str(out), "--mesh", str(BRACKET), "--lattice", str(tmp_path / "lat.json"), "--samples", "200"]
    assert commands.main([*args, "--patches", "region", "--frames", "paper"]) == 0  # not what it was made with
    err = capsys.readouterr().err
    assert "--patches is no longer used" in err and "--frames is no longer used" in err and ": OK (" in err


def test_an_older_style_file_is_checked_all_the_same(tmp_path, capsys):
    c, out, lat = bracket(tmp_path)
    old = tmp_path / "old.step"
    write_step(c.shape, old, "bracket")  # the header as before: no provenance
    assert read_provenance(old) is None and header_descriptions(old.read_text()) == ["Open CASCADE Model"]
    rep, _ = ffd2step.verify_file(old, BRACKET, lat, samples=300)
    assert rep.passed and rep.provenance is None and "older-style" in rep.notes[0]
    # a new file with its description taken out reads the same
    text = out.read_text()
    start = text.index("FILE_DESCRIPTION(")
    end = text.index(";", start)
    stripped = tmp_path / "stripped.step"
    stripped.write_text(text[:start] + "FILE_DESCRIPTION(('Open CASCADE Model'),'2;1')" + text[end:])
    rep, _ = ffd2step.verify_file(stripped, BRACKET, lat, samples=300)
    assert rep.passed and rep.provenance is None
    cmd = ["verify", str(stripped), "--mesh", str(BRACKET), "--lattice", str(tmp_path / "lat.json"), "--samples", "200"]
    assert commands.main(cmd) == 0 and "older-style" in capsys.readouterr().err


def test_a_wrong_mesh_and_a_wrong_lattice_are_named(tmp_path, capsys):
    c, out, lat = bracket(tmp_path)
    other = apply_all(ffd2step.default_lattice(c.mesh, (2, 2, 2), (5, 5, 5)), [parse("twist", "z:31")])
    write_lattice(other, tmp_path / "other.json")
    with pytest.raises(ffd2step.VerificationError, match="the lattice does not match the one bracket-region-exact"):
        ffd2step.verify_file(out, BRACKET, other)
    moved = c.mesh.raw.vertices.copy()
    moved[0, 0] += 1e-9  # a vertex a hair away: another mesh
    polys = [c.mesh.raw.indices[a:b].tolist() for a, b in zip(c.mesh.raw.offsets[:-1], c.mesh.raw.offsets[1:])]
    with pytest.raises(ffd2step.VerificationError) as err:
        ffd2step.verify_file(out, ffd2step.load(moved, polys), lat)
    assert len(err.value.failures) == 1 and err.value.failures[0].startswith("the mesh does not match the one")
    # the command line: exit 1 with that line, for each; the report is strict JSON
    base = ["verify", str(out), "--mesh", str(BRACKET)]
    assert commands.main([*base, "--lattice", str(tmp_path / "other.json"), "--report", str(tmp_path / "v.json")]) == 1
    line = capsys.readouterr().err.strip()
    assert line.startswith("the lattice does not match the one bracket-region-exact.step was made from"), line
    assert json.loads((tmp_path / "v.json").read_text())["passed"] is False
    obj = tmp_path / "cube.obj"
    trimesh.load(CUBE).export(obj)
    assert commands.main(["verify", str(out), "--mesh", str(obj), "--lattice", str(tmp_path / "lat.json")]) == 1
    assert capsys.readouterr().err.startswith("the mesh does not match the one")


def test_a_baseline_file_is_checked_for_what_it_claims(tmp_path):
    """A vertex-FFD file is not exact: valid and closed, its deviation measured, not failed."""
    for method, levels in (("vertex", 0), ("uniform", 1)):
        c, out, lat = bracket(tmp_path, method=method, levels=levels)
        rep, _ = ffd2step.verify_file(out, BRACKET, lat, samples=500)
        assert rep.passed, rep.failures
        assert rep.method == method and rep.valid and rep.solids == 1 and rep.free_edges == 0
        assert rep.max_deviation == pytest.approx(c.deviation(500), rel=1e-12)
        assert rep.max_deviation > 1e-4 * rep.bbox_diagonal


# --- all of the input, once: faces removed or doubled --------------------------------


def _shell_of(faces):
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Shell

    bb = BRep_Builder()
    shell = TopoDS_Shell()
    bb.MakeShell(shell)
    for f in faces:
        bb.Add(shell, f)
    return shell


@pytest.mark.parametrize("patches", ["region", "box"])
def test_a_face_removed_or_doubled_fails_the_area_invariant(tmp_path, patches):
    c, out, lat = bracket(tmp_path, patches)
    from ffd2step.occ_impl import faces_of

    faces = faces_of(read_step(out))
    for k in (0, len(faces) // 2):
        for mutated in (faces[:k] + faces[k + 1 :], faces + [faces[k]]):
            rep = check_shape(_shell_of(mutated), c.mesh, c.lattice, samples=0)
            assert any("not covered once" in f for f in rep.failures), rep.failures
    rep = check_shape(_shell_of(faces), c.mesh, c.lattice, samples=300)
    assert not any("covered" in f or "plane" in f for f in rep.failures), rep.failures


def test_a_face_removed_or_doubled_in_the_file_fails_verify(tmp_path):
    """The STEP model edited: one face taken out of the closed shell's list, or a copy
    of one (a new ADVANCED_FACE on the same bounds and surface) put in."""
    import re

    c, out, lat = bracket(tmp_path)
    text = out.read_text()
    start = text.index("CLOSED_SHELL('',(") + len("CLOSED_SHELL('',(")
    end = text.index("))", start)
    ids = text[start:end].replace("\n", "").replace(" ", "").split(",")
    face = re.search(rf"^{ids[3]} = (ADVANCED_FACE\(.*?\);)$", text, re.M | re.S).group(1)
    last = max(int(n) for n in re.findall(r"^#(\d+) =", text, re.M))
    copy = f"#{last + 1}"
    data_end = text.rindex("ENDSEC;")
    for name, kept, extra in (("removed", ids[1:], ""), ("doubled", [*ids, copy], f"{copy} = {face}\n")):
        bad = tmp_path / f"{name}.step"
        bad.write_text(text[:start] + ",".join(kept) + text[end:data_end] + extra + text[data_end:])
        rep, _ = ffd2step.verify_file(bad, BRACKET, lat, samples=300)
        assert rep.faces == len(kept), (name, rep.faces)
        assert not rep.passed and any("not covered once" in f for f in rep.failures), (name, rep.failures)


# --- the input's volume --------------------------------------------------------------


def hollow_box() -> trimesh.Trimesh:
    """A 20-cube with a 10-cube void: the void's faces face inward, as a void's do (volume 7000)."""
    outer = trimesh.creation.box(extents=(20.0, 20.0, 20.0))
    inner = trimesh.creation.box(extents=(10.0, 10.0, 10.0))
    inner.invert()
    return trimesh.util.concatenate([outer, inner])


def test_a_void_made_a_solid_fails_the_volume_check():
    """The outer and the inner box converted each as a solid (9000) against the input's 7000."""
    mesh = ffd2step.load(hollow_box())
    lat = random_lattice(mesh, amplitude=0.03, seed=4, twist_deg=20)
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    bb = BRep_Builder()
    both = TopoDS_Compound()
    bb.MakeCompound(both)
    for part in (trimesh.creation.box(extents=(20.0, 20.0, 20.0)), trimesh.creation.box(extents=(10.0, 10.0, 10.0))):
        bb.Add(both, ffd2step.convert(ffd2step.load(part), lat).shape)
    rep = check_shape(both, mesh, lat, samples=300)
    assert rep.input_volume == pytest.approx(mesh_volume(mesh, lat), rel=1e-12)
    assert rep.volume == pytest.approx(rep.input_volume + 2 * inner_volume(lat), rel=1e-9)
    assert any("is not the input's" in f for f in rep.failures), rep.failures
    assert not any("covered" in f for f in rep.failures), rep.failures  # every face is where the input is


def mesh_volume(mesh, lat) -> float:
    from ffd2step.checks.measure import triangles_volume

    raw = mesh.raw
    tri = raw.indices.reshape(-1, 3)
    return triangles_volume(np.clip(lat.frame.to_local(raw.vertices), *lat.box)[tri], lat)


def inner_volume(lat) -> float:
    inner = ffd2step.load(trimesh.creation.box(extents=(10.0, 10.0, 10.0)))
    return mesh_volume(inner, lat)


def test_the_volume_check_is_skipped_where_the_input_encloses_none(tmp_path):
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    open_box = trimesh.Trimesh(box.vertices, box.faces[2:], process=False)
    for mesh, why in ((open_box, "not closed and consistently wound"), (box.copy(), "not a positive one")):
        if why == "not a positive one":
            mesh.invert()
        m = ffd2step.load(mesh)
        c = ffd2step.convert(m, random_lattice(m, amplitude=0.03, seed=2))
        rep = c.write_step(tmp_path / "b.step", samples=200)
        assert rep.passed and rep.input_volume is None, rep.failures
        assert any(why in n for n in rep.notes), rep.notes


def test_a_hollow_box_is_one_solid_with_the_input_volume(tmp_path):
    mesh = ffd2step.load(hollow_box())
    lat = random_lattice(mesh, amplitude=0.03, seed=4, twist_deg=20)
    rep = ffd2step.convert(mesh, lat).write_step(tmp_path / "hollow.step", samples=300)
    assert rep.passed and rep.solids == 1 and rep.shells == 2
    assert rep.input_volume == pytest.approx(mesh_volume(mesh, lat), rel=1e-12)
    assert rep.volume == pytest.approx(rep.input_volume, rel=1e-9)


# --- the lattice's inverse -----------------------------------------------------------


def lattices(mesh):
    """Seeded random lattices: a twist of 90 degrees, noise 0.05 of the diagonal, rotated boxes."""
    yield random_lattice(mesh, (2, 2, 2), (5, 5, 5), amplitude=0.0, twist_deg=90)
    yield random_lattice(mesh, (3, 2, 2), (5, 4, 6), amplitude=0.05, seed=11)
    yield random_lattice(mesh, (1, 2, 3), (3, 5, 6), amplitude=0.05, seed=12, twist_deg=45)
    for seed in range(3):
        rng = np.random.default_rng(seed)
        frame = rotation_frame(rng.uniform(-1, 1, 3), rng.uniform(-180, 180, 3))
        local = frame.to_local(mesh.vertices)
        lat0 = identity_lattice(np.array([local.min(axis=0), local.max(axis=0)]), (2, 2, 2), (4, 5, 4), frame=frame)
        cp = lat0.control_points + rng.uniform(-1, 1, lat0.control_points.shape) * 0.05 * mesh.diagonal
        yield Lattice(lat0.degree, lat0.knots, cp, frame=frame)


@pytest.mark.parametrize("seed", range(4))
def test_preimage_planes_give_the_plane_back(seed):
    mesh = ffd2step.load(unit_cube())
    for lat in lattices(mesh):
        rng = np.random.default_rng(100 + seed)
        n = 200
        # planes through random points of the box, parameterized at random
        box = lat.box
        origin = lat.frame.to_world(box[0] + rng.random((n, 3)) * (box[1] - box[0]))
        du, dv = rng.normal(size=(n, 3)) * 0.1, rng.normal(size=(n, 3)) * 0.1
        uv = rng.uniform(-0.2, 0.2, (n, 1, 2)) + np.array([[0.0, 0.0], [0.25, 0.0], [0.0, 0.25]])
        pre = origin[:, None] + uv[..., :1] * du[:, None] + uv[..., 1:] * dv[:, None]
        inside = np.all((lat.frame.to_local(pre) >= box[0]) & (lat.frame.to_local(pre) <= box[1]), axis=2).all(axis=1)
        got = preimage_planes(lat, uv, lat.deform(pre.reshape(-1, 3)).reshape(-1, 3, 3))
        assert inside.sum() > n // 3 and got.converged[inside].all()
        scale = float(np.linalg.norm(lat.frame.to_world(box[1]) - lat.frame.to_world(box[0])))
        assert np.abs(got.points[inside] - pre[inside]).max() <= 1e-12 * scale
        assert np.abs(got.origin[inside] - origin[inside]).max() <= 1e-12 * scale
        assert np.abs(got.du[inside] - du[inside]).max() <= 1e-12 * scale
        assert np.abs(got.dv[inside] - dv[inside]).max() <= 1e-12 * scale


def test_outside_the_box_the_inverse_is_the_identity():
    mesh = ffd2step.load(unit_cube())
    lat = random_lattice(mesh, amplitude=0.05, seed=3, twist_deg=30)
    far = np.array([[3.0, 0.5, 0.5], [-1.0, -2.0, 0.2], [0.5, 0.5, 9.0]])
    x, ok = invert(lat, far)
    assert ok.all() and np.array_equal(x, far)


# --- strict JSON ---------------------------------------------------------------------


def test_reports_are_strict_json(tmp_path, capsys):
    """Points that find no face used to be written as "max_deviation": Infinity."""
    out = tmp_path / "c.step"
    assert commands.main(["convert", str(CUBE), "-o", str(out), "--twist", "z:20", "--quiet"]) == 0
    text = out.read_text()
    start = text.index("FILE_DESCRIPTION(")
    old = tmp_path / "old.step"  # an older-style file: checked against whatever mesh it is given
    old.write_text(text[:start] + "FILE_DESCRIPTION(('Open CASCADE Model'),'2;1')" + text[text.index(";", start) :])
    far = tmp_path / "far.stl"  # a sphere far from the cube: no sampled point finds a face
    trimesh.creation.icosphere(subdivisions=2).apply_translation((100.0, 0.0, 0.0)).export(far)
    lat = tmp_path / "far.json"
    assert commands.main(["lattice", str(far), "-o", str(lat), "--quiet"]) == 0
    report = tmp_path / "v.json"
    assert commands.main(["verify", str(old), "--mesh", str(far), "--lattice", str(lat), "--report", str(report)]) == 1

    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")

    data = json.loads(report.read_text(), parse_constant=refuse)
    assert data["passed"] is False and data["max_deviation"] is None
    assert any("found no face within" in f for f in data["failures"]), data["failures"]
    assert "found no face within" in capsys.readouterr().err


# --- input planes no face can tell apart ------------------------------------------------


def test_planes_a_face_cannot_tell_apart_are_joined():
    """A polygon of one face of a part whose float32 corners tilt its normal by a few
    cells is a cluster of its own; a face of the file within the match distance of
    both planes joins them (before: it went to whichever was nearer by rounding, and
    the faceplate below failed the area invariant with 11.3 where 2.5 was)."""
    # the tilted normal two cells of PLANE_CLUSTER_REL from the plane's (not neighbours,
    # two clusters), the face's normal one cell from each
    tilt = 1.5e-6
    v = np.array(
        [
            [0, 0, 0],
            [10, 0, 0],
            [10, 10, 0],
            [0, 10, 0],
            [11, 0, 0],
            [10, 1, tilt],
            [0, 0, 1e-3],
            [1, 0, 1e-3],
            [0, 1, 1e-3],
        ],
        dtype=float,
    )
    idx = np.array([0, 1, 2, 0, 2, 3, 1, 4, 5, 6, 7, 8])
    off = np.array([0, 3, 6, 9, 12])
    planes = input_planes(v, idx, off, np.ones(4, dtype=bool))
    diag = planes.diagonal
    assert len(np.unique(planes.cluster)) == 3 and plane_distance(diag) > 5 * tilt
    # two faces on z = 0 (the tilted plane is within the match distance of both)
    points = np.array(
        [[[8.0, 1.0, 0.0], [9.0, 1.0, 0.0], [8.5, 2.0, 0.0]], [[1.0, 8.0, 0.0], [2.0, 8.0, 0.0], [1.5, 9.0, 0.0]]]
    )
    normal = np.array([[0.0, -5e-7, 1.0], [0.0, -5e-7, 1.0]])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    where, also = planes.locate(normal, points)
    assert where[0] == where[1] == planes.cluster[0]
    assert {tuple(p) for p in also.tolist()} == {(planes.cluster[0], planes.cluster[2])}
    joined, label = planes.joined(also)
    assert joined.count == 2 and label[planes.cluster[0]] == label[planes.cluster[2]]
    assert joined.area[label[planes.cluster[0]]] == pytest.approx(100.5, rel=1e-12)
    assert joined.polygons.sum() == 4 and joined.area.sum() == pytest.approx(planes.area.sum(), rel=1e-15)
    # the plane 1e-3 above, farther than the match distance, stays apart
    assert label[planes.cluster[3]] != label[planes.cluster[0]]


def test_a_file_of_other_counts_fails_against_the_conversion_that_wrote_it(tmp_path):
    """``expected=``: the faces, shells and solids read back are those the core made;
    a box-mode file checked as the region-mode conversion's is not."""
    region, _, lat = bracket(tmp_path, "region")
    box = ffd2step.convert(ffd2step.load(BRACKET), lat, patches="box")
    out = tmp_path / "box.step"
    box.write_step(out, verify=False)
    shape = read_step(out)
    assert check_shape(shape, box.core, expected=box, samples=200).passed
    rep = check_shape(shape, box.core, expected=region, samples=200)
    assert f"{box.core.face_count} faces read back, {region.core.face_count} written" in rep.failures
    assert region.core.shell_counts() == (1, 1, 0) == box.core.shell_counts()
