"""CAD parts whose faces knot planes cross (docs/design.md, "CAD parts"): split along
the planes by Open CASCADE's splitter, each piece composed in its knot box. Small
build123d parts (a box, a cylinder, a cone, a sphere, a torus, a plate with holes,
a lofted B-spline part, a box with a spherical void) under a 4x4x4 degree-2 lattice
whose knot planes cross them off their centres, twisted and bent; the checks start
from the input (its own faces sampled, mapped by ``Lattice.deform``, found on any
face of the file read back); at the identity the area and volume are the input's."""

import hashlib
import json

import numpy as np
import pytest
from conftest import ROOT, files, missing, run

from ffd2step.app.edits import bend, twist
from ffd2step.errors import KnotPlaneError
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.occ_impl.cad import check_part, deform_part, part_bounds, write_part
from ffd2step.occ_impl.inspection import area_volume, faces_of, free_edge_count, is_valid, subshapes

bd = pytest.importorskip("build123d")

SHARED_PART = ROOT.parent / "shared" / "parts" / "voron-0" / "step" / "Hotend_Mount_Dragonfly_BMS_7_FINS.step"

#: Points on the deformed faces, relative to the diagonal.
POINT_REL = 1e-9
#: Area and volume at the identity, adaptive integration on both sides.
MEASURE_REL = 1e-9


def _plate():
    """A plate with three circular through holes."""
    plate = bd.Box(30, 20, 3)
    for x, y, r in ((-8, -3, 2.5), (4, 5, 3.0), (9, -5, 1.5)):
        plate -= bd.Pos(x, y, 0) * bd.Cylinder(r, 3)
    return plate


def _lofted():
    """A loft through three rectangles: B-spline side faces of degree (1, 2)."""
    with bd.BuildPart() as p:
        with bd.BuildSketch():
            bd.Rectangle(6, 4)
        with bd.BuildSketch(bd.Plane.XY.offset(4).move(bd.Location((0.5, 0.3, 0)))):
            bd.Rectangle(4, 5)
        with bd.BuildSketch(bd.Plane.XY.offset(8).move(bd.Location((1.0, 0.6, 0)))):
            bd.Rectangle(5, 3)
        bd.loft()
    return p.part


PARTS = {
    "box": lambda: bd.Box(10, 8, 6),
    "cylinder": lambda: bd.Cylinder(3, 8),
    "cone": lambda: bd.Cone(4, 1, 6),
    "sphere": lambda: bd.Sphere(5),
    "torus": lambda: bd.Torus(6, 2),
    "plate": _plate,
    "lofted": _lofted,
    "void": lambda: bd.Box(10, 10, 10) - bd.Sphere(3),
}


def lattices(shape):
    """The identity and a deformed 4x4x4 degree-2 lattice over a box a little larger
    than the part's, more so on the high side (its knot planes cross the part off
    its centre: off a cylinder's or a cone's axis too): twisted 30 degrees about z,
    bent 20 degrees about x."""
    lo, hi = part_bounds(shape)
    size = hi - lo
    lat = identity_lattice(np.array([lo - 0.05 * size, hi + 0.3 * size]), (2, 2, 2), (4, 4, 4))
    cp = bend(twist(lat.control_points, lat.box, 2, 30.0), lat.box, 0, 20.0)
    return lat, Lattice(lat.degree, lat.knots, cp)


@pytest.mark.parametrize("name", sorted(PARTS))
def test_split_part_deformed_exactly(name, tmp_path):
    shape = PARTS[name]().wrapped
    _, lat = lattices(shape)
    result = deform_part(shape, lat)
    assert result.split, "a knot plane crosses the part"
    assert sum(result.faces.values()) > len(faces_of(shape))
    path = tmp_path / f"{name}.step"
    write_part(result, path)
    check, back = check_part(shape, path, lat)
    assert check.valid and is_valid(back)
    assert check.file.free_edges == check.input.free_edges == free_edge_count(back) == 0
    assert check.file.solids == check.input.solids == 1
    assert check.points >= 10
    assert check.max_deviation <= POINT_REL * check.diagonal


@pytest.mark.parametrize("name", sorted(PARTS))
def test_identity_keeps_area_and_volume(name):
    """Under the identity lattice whose knot planes cross the part, the split part's
    pieces have the input's faces' area, and the deformed part the input's area and
    volume, to 1e-9 (adaptive integration)."""
    from ffd2step.occ_impl.cad import KnotBoxes
    from ffd2step.occ_impl.knot_split import split_part

    shape = PARTS[name]().wrapped
    identity, _ = lattices(shape)
    split = split_part(shape, identity, KnotBoxes(shape, identity))
    assert split is not None and split.split
    a0, v0 = area_volume(shape, 1e-11)
    pieces = sum(area_volume(f, 1e-11)[0] for f in faces_of(split.shape))
    assert pieces == pytest.approx(a0, rel=MEASURE_REL)
    result = deform_part(shape, identity)
    a1, v1 = area_volume(result.shape, 1e-11)
    assert a1 == pytest.approx(a0, rel=MEASURE_REL)
    assert v1 == pytest.approx(v0, rel=MEASURE_REL)


def test_void_and_orientation_kept():
    """The box with a spherical void: two shells, the inner one a void (the volume
    the box's less the sphere's), one solid."""
    from OCP.TopAbs import TopAbs_SHELL, TopAbs_SOLID

    shape = PARTS["void"]().wrapped
    identity, lat = lattices(shape)
    result = deform_part(shape, identity)
    assert len(subshapes(result.shape, TopAbs_SHELL)) == 2
    assert len(subshapes(result.shape, TopAbs_SOLID)) == 1
    _, v = area_volume(result.shape, 1e-11)
    assert v == pytest.approx(1000 - 4 / 3 * np.pi * 27, rel=MEASURE_REL)


def test_split_is_reported():
    """The report counts the input's faces split per surface type and the pieces they
    became, and the new edges on the knot planes with their largest tolerance."""
    from ffd2step.app.cad_conversion import convert_part

    shape = PARTS["plate"]().wrapped
    _, lat = lattices(shape)
    stats = convert_part(shape, lat).statistics()
    kinds = stats["faces_by_type"]
    assert kinds["Plane"]["split"] >= 2 and kinds["CylindricalSurface"]["split"] >= 1
    assert all(row["pieces"] >= 2 * row["split"] for row in kinds.values())
    assert stats["split"]["faces"] == sum(row["split"] for row in kinds.values())
    assert stats["faces"] == sum(row["exact"] for row in kinds.values()) > stats["input"]["faces"]
    assert stats["split"]["section_edges"]["Line"]["count"] > 0
    assert all(0 < e["max_tolerance"] < 1e-5 for e in stats["split"]["section_edges"].values())


def test_bezier_lattice_splits_nothing(tmp_path):
    """One span per axis: no knot plane, no split, and the bytes written are those of
    the composition without the splitter (the same face order and topology)."""
    from ffd2step.occ_impl.cad import KnotBoxes, _Rebuild, face_boxes, lipschitz_bound
    from ffd2step.occ_impl.inspection import bounding_box
    from ffd2step.occ_impl.knot_split import split_part
    from ffd2step.tolerances import FIT_REL

    shape = PARTS["plate"]().wrapped
    lat0 = identity_lattice(part_bounds(shape), (2, 2, 2), (3, 3, 3))
    lat = Lattice(lat0.degree, lat0.knots, twist(lat0.control_points, lat0.box, 2, 20.0))
    boxes = KnotBoxes(shape, lat)
    assert split_part(shape, lat, boxes) is None
    result = deform_part(shape, lat)
    assert result.split == {} and result.knot_split is None
    diag = float(np.linalg.norm(np.diff(np.array(bounding_box(shape)), axis=0)))
    plain = _Rebuild(shape, boxes, face_boxes(shape, lat, boxes), FIT_REL * diag, lipschitz_bound(lat), diag)
    for d, r in (("a", result), ("b", plain.result)):
        (tmp_path / d).mkdir()
        write_part(r, tmp_path / d / "out.step")
    digest = [hashlib.sha256((tmp_path / d / "out.step").read_bytes()).hexdigest() for d in "ab"]
    assert digest[0] == digest[1]


def test_a_loose_edge_across_a_knot_plane_is_refused():
    """An edge on no face is not split: a knot plane across it is refused by name."""
    edge = bd.Edge.make_line((-5, 0, 0), (5, 0, 0))
    shape = bd.Compound([bd.Box(10, 8, 6), edge]).wrapped
    _, lat = lattices(shape)
    with pytest.raises(KnotPlaneError, match="an edge on no face crosses a knot plane"):
        deform_part(shape, lat)


@pytest.mark.slow
def test_cli_splits_a_real_part(tmp_path):
    """``ffd2step convert PART.step -o OUT.step --points 4 4 4 --twist z:30`` on the
    smallest shared Voron part: faces split, the file valid, closed, one solid, its
    faces within 1e-9 of the diagonal of the input's mapped points."""
    if not SHARED_PART.exists():
        missing(f"{SHARED_PART} is absent (the shared CAD parts live in ../shared/parts)")
    out, rep = tmp_path / "out.step", tmp_path / "out.json"
    r = run("convert", SHARED_PART, "-o", out, "--points", "4", "4", "4", "--twist", "z:30", "--report", rep)
    assert r.returncode == 0, r.stderr
    assert files(tmp_path) == ["out.json", "out.step"]
    assert " split into " in r.stderr, r.stderr
    report = json.loads(rep.read_text())
    assert report["verified"] and report["valid"] and report["solids"] == report["input_solids"] == 1
    assert report["input"]["faces"] == 49 and report["faces"] > 49 and report["split"]["faces"] > 0
    assert report["checks"]["file"]["free_edges"] == 0
    assert report["max_deviation"] <= POINT_REL * report["bbox_diagonal"]


def test_section_bsplines_are_lowered():
    """Open CASCADE's sections of a plane across the lofted part's B-spline faces are
    of degree 7 and 8 (28 and 32 once composed, above 25): approximated again at
    degree 3, counted, every degree made within 25."""
    from ffd2step.app.cad_conversion import convert_part

    shape = PARTS["lofted"]().wrapped
    _, lat = lattices(shape)
    stats = convert_part(shape, lat).statistics()
    assert stats["split"]["lowered"] >= 1
    assert stats["split"]["section_edges"]["BSplineCurve"]["count"] >= stats["split"]["lowered"]
    assert stats["curve_degree"] <= 25 and max(stats["max_degree"]) <= 25


def _torus_distance(points: np.ndarray, torus) -> np.ndarray:
    """(n, 3) -> (n,): the distance to a ``gp_Torus`` (the input face's own), from its
    equation."""
    position = torus.Position()
    centre, axis = np.array(position.Location().Coord()), np.array(position.Direction().Coord())
    rel = points - centre
    height = rel @ axis
    rho = np.linalg.norm(rel - height[:, None] * axis, axis=1)
    return np.abs(np.hypot(rho - torus.MajorRadius(), height) - torus.MinorRadius())


def test_torus_sections_are_made_on_the_torus_and_the_plane():
    """The splitter's sections of a torus are C1 B-splines 5.5e-7 off it; made anew
    (:func:`.knot_split._smooth_sections`), every one lies on the torus (its own
    equation) and on a knot plane to 1e-9 of the diagonal, its pcurve within
    Open CASCADE's confusion of its curve, and it is C2."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_C2, GeomAbs_Torus
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

    from ffd2step.occ_impl.cad import KnotBoxes
    from ffd2step.occ_impl.inspection import shape_map
    from ffd2step.occ_impl.knot_split import split_part

    shape = bd.Torus(6, 2, major_angle=90).wrapped
    adaptors = [BRepAdaptor_Surface(f) for f in faces_of(shape)]
    torus = next(a.Torus() for a in adaptors if a.GetType() == GeomAbs_Torus)
    _, lat = lattices(shape)
    split = split_part(shape, lat, KnotBoxes(shape, lat))
    assert split is not None and len(split.smoothed) >= 2
    lo, hi = part_bounds(shape)
    diag = float(np.linalg.norm(hi - lo))
    frame = lat.frame
    gradient = frame.to_local(np.eye(3)) - frame.to_local(np.zeros((1, 3)))  # (3 world, 3 local)
    edges = shape_map(split.shape, TopAbs_EDGE)
    faces_of_edge = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(split.shape, TopAbs_EDGE, TopAbs_FACE, faces_of_edge)
    for k in sorted(split.smoothed):
        e = TopoDS.Edge_s(edges.FindKey(k))
        curve = BRep_Tool.Curve_s(e, 0.0, 0.0)
        t0, t1 = BRep_Tool.Range_s(e)
        ts = np.linspace(t0, t1, 101)
        pts = np.array([curve.Value(float(t)).Coord() for t in ts])
        assert _torus_distance(pts, torus).max() <= 1e-9 * diag
        local = frame.to_local(pts)
        planes = [
            np.abs(local[:, axis] - value).max() / np.linalg.norm(gradient[:, axis]) for axis, value in split.planes
        ]
        assert min(planes) <= 1e-9 * diag
        assert curve.Continuity().value >= GeomAbs_C2.value
        for f in faces_of_edge.FindFromKey(e):
            face = TopoDS.Face_s(f)
            surface, pcurve = BRepAdaptor_Surface(face), BRep_Tool.CurveOnSurface_s(e, face, 0.0, 0.0)
            on = np.array([surface.Value(*pcurve.Value(float(t)).Coord()).Coord() for t in ts])
            assert np.linalg.norm(on - pts, axis=1).max() <= min(1e-7, BRep_Tool.Tolerance_s(e))
        for v, t in ((TopExp.FirstVertex_s(e), t0), (TopExp.LastVertex_s(e), t1)):  # the ends covered
            assert BRep_Tool.Pnt_s(v).Distance(curve.Value(t)) <= BRep_Tool.Tolerance_s(v)


def test_a_torus_split_by_knot_planes_integrates_by_default(tmp_path):
    """A quarter torus under a 4x4x4 lattice: with the splitter's sections (C1, the
    pcurves in their parameter) Open CASCADE's default integration was 1e-7 off its
    adaptive one; with the sections made anew within 1e-10 (its input: 1e-16)."""
    from ffd2step.app.cad_conversion import convert_part

    shape = bd.Torus(6, 2, major_angle=90).wrapped
    _, lat = lattices(shape)
    conversion = convert_part(shape, lat)
    result = conversion.result
    assert len(result.knot_split.smoothed) == conversion.statistics()["split"]["smoothed"] >= 2
    path = tmp_path / "torus.step"
    write_part(result, path)
    check, back = check_part(shape, path, lat)
    assert check.valid and check.file.free_edges == 0 and check.file.solids == 1
    assert check.max_deviation <= POINT_REL * check.diagonal
    (a0, v0), (a1, v1) = area_volume(back), area_volume(back, 1e-11)
    assert abs(a0 - a1) <= 1e-10 * a1 and abs(v0 - v1) <= 1e-10 * v1, (a0 / a1 - 1, v0 / v1 - 1)


@pytest.mark.parametrize("shear", [0.0, 0.3], ids=["rotated", "sheared"])
def test_oriented_lattice(shear, tmp_path):
    """A lattice in a rotated (and a sheared) frame: its knot planes are oblique world
    planes; the pieces are placed by their bounds in the frame's own coordinates."""
    from ffd2step.geometry.box_frame import Frame

    c, s = np.cos(np.radians(35)), np.sin(np.radians(35))
    axes = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
        [[1.0, 0.0, 0.0], [0.0, np.cos(0.3), np.sin(0.3)], [0.0, -np.sin(0.3), np.cos(0.3)]]
    )
    axes[1] += shear * axes[0]
    frame = Frame(origin=np.array([0.3, -0.2, 0.1]), axes=axes)
    shape = (bd.Box(20, 15, 10) - bd.Cylinder(3, 10) + bd.Pos(0, 0, 5) * bd.Sphere(4)).wrapped
    lo, hi = part_bounds(shape)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    local = frame.to_local(corners)
    lat0 = identity_lattice(np.array([local.min(0), local.max(0)]), (2, 2, 2), (5, 4, 4), margin=0.05, frame=frame)
    lat = Lattice(lat0.degree, lat0.knots, twist(lat0.control_points, lat0.box, 2, 25.0), frame=frame)
    result = deform_part(shape, lat)
    assert result.split
    write_part(result, tmp_path / "oriented.step")
    check, _ = check_part(shape, tmp_path / "oriented.step", lat)
    assert check.valid and check.file.free_edges == 0 and check.file.solids == check.input.solids == 1
    assert check.max_deviation <= POINT_REL * check.diagonal


@pytest.mark.parametrize("name", ["face", "open shell"])
def test_open_parts_split(name, tmp_path):
    """A loose face and an open shell: split along the knot planes, their free edges
    are split too (more of them), their free boundaries not; the checks pass."""
    from ffd2step.app.cad_conversion import convert_part

    part = bd.Face.make_rect(10, 8) if name == "face" else bd.Shell(bd.Box(4, 4, 4).faces()[:3])
    shape = bd.Compound([part]).wrapped
    _, lat = lattices(shape)
    conversion = convert_part(shape, lat)
    assert conversion.result.split
    check = conversion.write_step(tmp_path / "open.step")
    assert (
        check.file.free_edges > check.input.free_edges
        and check.file.free_boundaries == check.input.free_boundaries == 1
    )
    assert check.max_deviation <= POINT_REL * check.diagonal
