"""Open CASCADE's default area and volume integration (``BRepGProp`` without an
epsilon: FreeCAD's ``Volume``, CadQuery's ``Volume()``, build123d's ``volume``) on a
deformed CAD part read back (docs/design.md, "CAD parts", "Open CASCADE facts").

Its inner Gauss rule runs over u across the whole face and its outer rule over each
edge's whole parameter: a face whose knots are all in one parameter is written with
them in v, and each edge is cut where it crosses such a face's v-knot lines and at its
own arcs' junctions; a fillet's quarter turn is one arc. On planes, cylinders, cones
and fillets (the constructed parts here) the default integration then agrees with the
adaptive one to 1e-10 or better, the scale of the shared parts' inputs' own
differences (1.3e-9 to 9.1e-7 of the area); before, 2e-5 to 3.5e-2. The faces are the
input's, one each."""

import numpy as np
import pytest
from conftest import ROOT, missing
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy
from OCP.GeomAbs import GeomAbs_Circle, GeomAbs_Cylinder
from OCP.gp import gp_Vec2d
from OCP.TopAbs import TopAbs_EDGE
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS
from test_cad_parts import _revolved, _revolved_spline  # the same parts as the exactness tests

from ffd2step.app.edits import bend, twist
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.occ_impl.cad import CadResult, check_part, deform_part, part_bounds, read_part, write_part
from ffd2step.occ_impl.inspection import area_volume, faces_of, surface_kind

bd = pytest.importorskip("build123d")

#: The default integration against the adaptive one, relative.
DEFAULT_REL = 1e-10
#: Points on the deformed faces, as for every part (tests/test_cad_parts.py).
POINT_REL = 1e-9
#: The smallest shared Voron part: Fusion 360's loose pcurves on its cylinders.
LOOSE_PART = ROOT.parent / "shared" / "parts" / "voron-0" / "step" / "Hotend_Mount_Dragonfly_BMS_7_FINS.step"
#: The shared Voron part whose pcurves lie on their curves.
CLEAN_PART = ROOT.parent / "shared" / "parts" / "voron-0" / "step" / "Hotend_Mount_Dragon.step"


def _plate():
    """A plate with two holes, its vertical edges filleted."""
    plate = bd.Box(30, 20, 5) - bd.Pos(-7, 0, 0) * bd.Cylinder(3, 5) - bd.Pos(8, 3, 0) * bd.Cylinder(2, 5)
    return bd.fillet(plate.edges().filter_by(bd.Axis.Z).group_by(bd.Axis.X)[0], 3.0)


PARTS = {
    "cylinder": lambda: bd.Cylinder(3, 10),
    "cone": lambda: bd.Cone(4, 2, 6),
    "holed_box": lambda: bd.Box(20, 15, 10) - bd.Cylinder(3, 10),
    "revolved": _revolved,
    "plate": _plate,
    "filleted": lambda: bd.fillet(bd.Box(12, 10, 8).edges(), 2.0),
}


def _lattice(shape) -> Lattice:
    """A 3x3x3 Bézier lattice (degree 2) over the part's box, twisted 30 degrees about
    z and bent 20 degrees about x (the bench's CAD deformation)."""
    lat = identity_lattice(part_bounds(shape), (2, 2, 2), (3, 3, 3))
    cp = bend(twist(lat.control_points, lat.box, 2, 30.0), lat.box, 0, 20.0)
    return Lattice(lat.degree, lat.knots, cp)


def _difference(shape) -> np.ndarray:
    """(area, volume): the default integration's relative difference from the adaptive one."""
    coarse, fine = np.array(area_volume(shape)), np.array(area_volume(shape, 1e-11))
    return np.abs(coarse - fine) / np.abs(fine)


def _deformed_and_checked(shape, lat: Lattice, path) -> tuple[int, CadResult]:
    """Deform, write and read back the part: valid, exact, closed, and integrated by
    default within :data:`DEFAULT_REL` of the adaptive rule; (the faces read back,
    the deformation's result)."""
    result = deform_part(shape, lat)
    write_part(result, path)
    check, back = check_part(shape, path, lat)
    assert check.valid
    assert check.max_deviation <= POINT_REL * check.diagonal
    assert check.file.free_edges == 0
    assert np.all(_difference(back) <= DEFAULT_REL), _difference(back)
    return len(faces_of(back)), result


@pytest.mark.parametrize("name", sorted(PARTS))
def test_default_integration_of_the_result(name, tmp_path):
    shape = PARTS[name]().wrapped
    assert _deformed_and_checked(shape, _lattice(shape), tmp_path / f"{name}.step")[0] == len(faces_of(shape))


def test_faces_knotted_in_u_are_transposed_and_their_edges_cut():
    """A cylinder (a whole turn: four arcs in its angle) is written with the angle as
    v; its two circles are cut at the arcs' junctions, four edges each; the seam is
    not cut. A fillet's quarter turns are one arc: nothing transposed, nothing cut."""
    result = deform_part(bd.Cylinder(3, 10).wrapped, _lattice(bd.Cylinder(3, 10).wrapped))
    assert (result.transposed, result.cut_edges, result.edge_pieces) == (1, 2, 8)
    filleted = bd.fillet(bd.Box(12, 10, 8).edges(), 2.0).wrapped
    result = deform_part(filleted, _lattice(filleted))
    assert (result.transposed, result.cut_edges) == (0, 0)


def _split_lattice(shape) -> Lattice:
    """A 4x4x4 degree-2 B-spline lattice over the part's box (knot planes at its
    thirds: faces split along them), twisted and bent as :func:`_lattice`."""
    lat = identity_lattice(part_bounds(shape), (2, 2, 2), (4, 4, 4))
    cp = bend(twist(lat.control_points, lat.box, 2, 30.0), lat.box, 0, 20.0)
    return Lattice(lat.degree, lat.knots, cp)


@pytest.mark.parametrize("name", ["cylinder", "holed_box", "plate"])
def test_default_integration_of_a_result_split_along_knot_planes(name, tmp_path):
    """Pieces of faces split along knot planes are transposed as whole faces are (the
    plate's fillet and hole pieces knotted in their angle only): before, the plate's
    result was 2.1e-5 off in area and 1.7e-3 in volume by default, the Dragon's under
    a 4x4x4 lattice 1.1e-4 and 1.3e-3. (The revolved part split so is 3.5e-10 off in
    volume with or without: its plane pieces, nothing transposed or cut there.)"""
    shape = PARTS[name]().wrapped
    assert _deformed_and_checked(shape, _split_lattice(shape), tmp_path / f"{name}.step")[0] > len(faces_of(shape))


BALLS = {
    "torus": lambda: bd.Torus(6, 2),
    "holed_ball": lambda: bd.Sphere(5) - bd.Cylinder(2, 12),  # its sphere trimmed by two circles
}


@pytest.mark.parametrize("split", [False, True])
@pytest.mark.parametrize("name", sorted(BALLS))
def test_faces_with_arcs_both_ways_are_split_along_their_u_arcs(name, split, tmp_path):
    """A whole torus, or a sphere with holes at its poles, has knots both ways (arcs
    in u and in v): no transposition leaves its inner rule smooth, and by default the
    torus's image was 7.4e-4 off in area. Split along its u-iso lines into quarter
    turns, each piece has its knots in v only; the holed ball's sphere is cut across
    its two circles, which its cylinder shares. The same under a lattice whose knot
    planes split it further. (A sphere face at a pole is left whole: below.)"""
    shape = BALLS[name]().wrapped
    lat = _split_lattice(shape) if split else _lattice(shape)
    faces, result = _deformed_and_checked(shape, lat, tmp_path / f"{name}.step")
    assert result.knot_split is not None and result.knot_split.arc_split == 1
    assert faces >= len(faces_of(shape)) + 3


POLES = {
    "sphere": lambda: bd.Sphere(5),
    "dome": lambda: bd.Sphere(5, arc_size1=0),
    "capsule": lambda: bd.Cylinder(3, 10) + bd.Pos(0, 0, 5) * bd.Sphere(3) + bd.Pos(0, 0, -5) * bd.Sphere(3),
    "tilted": lambda: bd.Pos(1, 2, 3) * bd.Rot(30, 20, 10) * bd.Sphere(4),  # its u one span of degree 24
    "sphere200": lambda: bd.Sphere(5, arc_size3=200),  # one span without a cut
}


@pytest.mark.parametrize("name", sorted(POLES))
def test_sphere_faces_at_a_pole_are_halves_of_one_span_in_u(name, tmp_path):
    """A sphere face reaching a pole has its pole edges along u, so its knots in u
    cannot be moved to v (transposed, a pole edge would run across them, and the
    STEP reader makes a degenerate edge anew, whole): by default a whole sphere's
    image was 2.3e-4 off in area, a dome's 2.8e-4, a capsule's 6.7e-5. It is cut
    into halves (two meet at a pole; four quarters made FreeCAD 0.20's ``check(True)``
    find a self-intersection there), each with its u as one span: no knot in u."""
    shape = POLES[name]().wrapped
    faces, result = _deformed_and_checked(shape, _lattice(shape), tmp_path / f"{name}.step")
    spheres = sum(surface_kind(f) == "SphericalSurface" for f in faces_of(shape))
    halves = 0 if name == "sphere200" else spheres
    cylinders = sum(surface_kind(f) == "CylindricalSurface" for f in faces_of(shape))
    assert faces == len(faces_of(shape)) + halves and result.transposed == cylinders  # no sphere piece
    # u as one quartic span: 4 per lattice degree, of x and y only where the axis is z
    assert result.degrees["SphericalSurface"][0] == (24 if name == "tilted" else 16)


def test_a_pole_sphere_whose_one_span_is_above_the_degree_keeps_its_arcs(tmp_path):
    """Under a lattice of degrees (2, 2, 3) a tilted sphere's u as one span would be
    of degree 4 x 7 = 28, above Open CASCADE's 25: its halves keep their C1 arcs (3 x 7
    = 21), and the part is not built with quadratic arcs (C0 joins) for it."""
    shape = (bd.Pos(1, 2, 3) * bd.Rot(30, 20, 10) * bd.Sphere(4)).wrapped
    lat = identity_lattice(part_bounds(shape), (2, 2, 3), (3, 3, 4))
    lat = Lattice(lat.degree, lat.knots, twist(lat.control_points, lat.box, 2, 30.0))
    result = deform_part(shape, lat)
    assert not result.quadratic_arcs and result.degrees["SphericalSurface"][0] == 21
    write_part(result, tmp_path / "sphere.step")
    check, _ = check_part(shape, tmp_path / "sphere.step", lat)
    assert check.valid and check.file.free_edges == 0 and check.max_deviation <= POINT_REL * check.diagonal


def _knob(angle: float = 360.0):
    """A spline profile revolved about the axis it reaches at both ends: one surface
    of revolution with degenerate edges (an apex at each end), knots in v."""
    profile = bd.Wire([bd.Spline((0, 0, 0), (2, 0, 1), (3, 0, 3), (0, 0, 6)), bd.Line((0, 0, 6), (0, 0, 0))])
    return bd.revolve(bd.Face(profile), bd.Axis.Z, angle)


REVOLVED = {"knob": _knob, "half_knob": lambda: _knob(180.0), "revolved_spline": _revolved_spline}


@pytest.mark.parametrize("name", sorted(REVOLVED))
def test_surfaces_of_revolution_are_one_span_in_u(name, tmp_path):
    """A surface of revolution of a B-spline profile has knots both ways; its u as
    one span leaves them in v only (a whole turn cut into halves first): by default
    the knob was 4.4e-4 off, its half 8.7e-5, the revolved spline 1.4e-4 (its input
    itself 3.7e-4)."""
    shape = REVOLVED[name]().wrapped
    faces, result = _deformed_and_checked(shape, _lattice(shape), tmp_path / f"{name}.step")
    whole = name != "half_knob"
    assert faces == len(faces_of(shape)) + whole and result.degrees["SurfaceOfRevolution"][0] == 16


def test_a_revolved_circle_is_not_cut(tmp_path):
    """A surface of revolution of a circle to its axis (a ball as some exporters write
    it), its v-range shifted by a half turn: the splitter did not use u-iso edges of
    it (a knot-plane error under a 4x4x4 lattice). It is not cut into halves, and
    splits along the knot planes as before: valid, exact."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.Geom import Geom_Circle, Geom_SurfaceOfRevolution
    from OCP.gp import gp_Ax1, gp_Ax2, gp_Dir, gp_Pnt
    from OCP.ShapeFix import ShapeFix_Shape
    from OCP.TopoDS import TopoDS_Shell, TopoDS_Solid

    circle = Geom_Circle(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(0, -1, 0), gp_Dir(0, 0, 1)), 3.0)
    surface = Geom_SurfaceOfRevolution(circle, gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)))
    face = BRepBuilderAPI_MakeFace(surface, 0.0, 2 * np.pi, np.pi, 2 * np.pi, 1e-7).Face()
    builder, shell, solid = BRep_Builder(), TopoDS_Shell(), TopoDS_Solid()
    builder.MakeShell(shell)
    builder.Add(shell, face)
    builder.MakeSolid(solid)
    builder.Add(solid, shell)
    fix = ShapeFix_Shape(solid)
    fix.Perform()
    shape = fix.Shape()
    lat = _split_lattice(shape)
    result = deform_part(shape, lat)
    assert result.knot_split.arc_split == 0
    write_part(result, tmp_path / "ball.step")
    check, _ = check_part(shape, tmp_path / "ball.step", lat)
    assert check.valid and check.file.free_edges == 0 and check.max_deviation <= POINT_REL * check.diagonal


def test_a_sphere_at_its_poles_split_along_knot_planes(tmp_path):
    """The same under a lattice whose knot planes split the sphere further: 8 pieces;
    and a 200-degree ball (which crashed there before its u was one span: its pole
    edge was cut, and a degenerate edge has no curve to cut) valid and exact."""
    shape = bd.Sphere(5).wrapped
    assert _deformed_and_checked(shape, _split_lattice(shape), tmp_path / "sphere.step")[0] == 8
    part = bd.Sphere(5, arc_size3=200).wrapped
    result = deform_part(part, _split_lattice(part))
    write_part(result, tmp_path / "sphere200.step")
    check, _ = check_part(part, tmp_path / "sphere200.step", _split_lattice(part))
    assert check.valid and check.file.free_edges == 0 and check.max_deviation <= POINT_REL * check.diagonal


def test_a_degenerate_edge_is_never_cut(tmp_path):
    """A pointed cone as read from a STEP file: its apex is a degenerate edge (no
    curve), along u at the apex's v, across the v-knots of the cone written
    transposed; cutting it there crashed the conversion (``AttributeError`` on the
    missing curve). It is left whole (the STEP reader makes degenerate edges anew,
    whole, anyway)."""
    src = tmp_path / "cone.step"
    bd.export_step(bd.Cone(4, 0, 6), str(src))
    shape = read_part(src)
    faces, result = _deformed_and_checked(shape, _lattice(shape), tmp_path / "out.step")
    assert faces == 2 and result.transposed == 1


def _loose_slot(gap: float = 1e-4):
    """A plate with a slot through it whose half-cylinders' pcurves of their
    semicircles are moved ``gap`` along the axis, the edges' tolerances raised to
    cover it: loose pcurves, as Fusion 360 writes them (docs/design.md, "CAD
    parts"), on edges of two arcs each."""
    part = bd.Box(30, 20, 5) - bd.extrude(bd.SlotOverall(16, 6), 5, both=True)
    shape = BRepBuilderAPI_Copy(part.wrapped).Shape()
    builder = BRep_Builder()
    for face in faces_of(shape):
        if BRepAdaptor_Surface(face).GetType() != GeomAbs_Cylinder:
            continue
        it = TopExp_Explorer(face, TopAbs_EDGE)
        while it.More():
            edge = TopoDS.Edge_s(it.Current())
            if BRepAdaptor_Curve(edge).GetType() == GeomAbs_Circle:
                pcurve = BRep_Tool.CurveOnSurface_s(edge, face, 0.0, 0.0)
                builder.UpdateEdge(edge, pcurve.Translated(gp_Vec2d(0.0, gap)), face, 2.0 * gap)
            it.Next()
    return shape


def _face_differences(shape) -> np.ndarray:
    """(f,): per face, the default area integration minus the adaptive one, over the
    part's area."""
    total = area_volume(shape, 1e-11)[0]
    return np.array([area_volume(f)[0] - area_volume(f, 1e-11)[0] for f in faces_of(shape)]) / total


def test_loose_conic_edges_are_one_span(tmp_path):
    """A loose edge is left whole (the STEP reader would re-make a cut part's pcurve
    badly), so a circle of two arcs or more would keep their junction inside one Gauss
    rule: the slot's two planes were 3.3e-5 of the area off by default. Written as
    one span, each plane's pcurve of it (the conic) has no junction: within
    DEFAULT_REL. (The half-cylinders' fitted pcurves of those edges still run across
    their faces' v-knots, left uncut: 1.1e-5 each, before 3.4e-6.)"""
    shape = _loose_slot()
    lat = _lattice(shape)
    result = deform_part(shape, lat)
    assert result.one_span_edges == 4 and result.cut_edges == 0
    path = tmp_path / "slot.step"
    write_part(result, path)
    check, back = check_part(shape, path, lat)
    assert check.valid and check.file.free_edges == 0 and check.file.solids == 1
    assert check.max_deviation <= POINT_REL * check.diagonal
    kinds = np.array([surface_kind(f) for f in faces_of(shape)])  # the result keeps the faces' order
    planes = _face_differences(back)[kinds == "Plane"]
    assert len(planes) == 8 and np.abs(planes).max() <= DEFAULT_REL, planes


@pytest.mark.slow
def test_tight_spline_edges_are_cut_at_their_knots(tmp_path):
    """The Dragon (tight pcurves; faces split by the knot planes of a 4x4x4 lattice)
    has B-spline edges on faces without u-knots: left whole at their own knots its
    result was 6.9e-10 off in area and 2.2e-9 in volume by default (its input 3.3e-7
    and 3.1e-7); cut there too, each part one polynomial piece, within
    :data:`DEFAULT_REL` of the adaptive rule."""
    if not CLEAN_PART.exists():
        missing(f"{CLEAN_PART} is absent (the shared CAD parts live in ../shared/parts)")
    shape = read_part(CLEAN_PART)
    lat = identity_lattice(part_bounds(shape), (2, 2, 2), (4, 4, 4))
    lat = Lattice(lat.degree, lat.knots, bend(twist(lat.control_points, lat.box, 2, 30.0), lat.box, 0, 20.0))
    result = deform_part(shape, lat)
    assert result.knot_split is not None
    path = tmp_path / "part.step"
    write_part(result, path)
    check, back = check_part(shape, path, lat)
    assert check.valid and check.file.free_edges == 0 and check.file.solids == 1
    assert check.max_deviation <= POINT_REL * check.diagonal
    assert np.all(_difference(back) <= DEFAULT_REL), _difference(back)


def test_the_loose_shared_part_integrates_as_well_as_its_input(tmp_path):
    """The Dragonfly's loose circles (225 and 228 degrees, their pcurves on cylinders
    1.2e-3 off) bound two planes: left whole as chains of arcs, its result was 1.9e-6
    off in area by default (its input 3.8e-7); as one span each, at most its input's,
    in area and in volume."""
    if not LOOSE_PART.exists():
        missing(f"{LOOSE_PART} is absent (the shared CAD parts live in ../shared/parts)")
    shape = read_part(LOOSE_PART)
    lat = _lattice(shape)
    result = deform_part(shape, lat)
    assert result.one_span_edges == 2
    path = tmp_path / "part.step"
    write_part(result, path)
    check, back = check_part(shape, path, lat)
    assert check.valid and check.file.free_edges == 0 and check.file.solids == 1
    assert np.all(_difference(back) <= _difference(shape)), (_difference(back), _difference(shape))
