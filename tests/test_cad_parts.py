"""CAD parts deformed exactly (docs/design.md, "CAD parts"): small build123d parts (a
box with a hole, fillets, a sphere, a torus, revolved parts, a loft, an extruded
spline, a hollow box with an inner shell) and the smallest shared Voron part, under a
3x3x3 Bézier lattice (degree 2) twisted and with noise, written as STEP and read
back. Every check starts from the input: points sampled inside the input's faces
through its own surfaces, mapped by ``Lattice.deform``, must lie on the faces of the
file read back."""

import re
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, missing

from ffd2step.app.edits import noise, twist
from ffd2step.errors import DegreeError
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.occ_impl.cad import check_part, deform_part, part_bounds, read_part, write_part
from ffd2step.occ_impl.inspection import area_volume, bounding_box, is_valid

build123d = pytest.importorskip("build123d")
bd = build123d

SHARED_PART = ROOT.parent / "shared" / "parts" / "voron-0" / "step" / "Hotend_Mount_Dragonfly_BMS_7_FINS.step"

#: Points on the deformed faces: the file's numbers have 17 digits, so what is left
#: is the rounding of the composition; 1e-9 of the diagonal is the brief's bound.
POINT_REL = 1e-9
#: Area and volume at the identity, adaptive integration on both sides.
MEASURE_REL = 1e-9


def _revolved():
    with bd.BuildPart() as p:
        with bd.BuildSketch(bd.Plane.XZ):
            with bd.BuildLine():
                bd.Polyline((0, 0), (4, 0), (4, 2), (2.5, 3.5), (2.5, 6), (0, 6), close=True)
            bd.make_face()
        bd.revolve(axis=bd.Axis.Z)
    return p.part


def _revolved_spline():
    with bd.BuildPart() as p:
        with bd.BuildSketch(bd.Plane.XZ):
            with bd.BuildLine():
                bd.Spline((0, 0), (3, 1), (2, 3), (3.5, 5), (0, 6))
                bd.Line((0, 6), (0, 0))
            bd.make_face()
        bd.revolve(axis=bd.Axis.Z, revolution_arc=270)
    return p.part


def _loft(first, then=(lambda: bd.Rectangle(4, 5), lambda: bd.Rectangle(5, 3))):
    """A loft through ``first`` and two more sections, 4 apart."""
    with bd.BuildPart() as p:
        with bd.BuildSketch():
            first()
        for k, section in enumerate(then, 1):
            with bd.BuildSketch(bd.Plane.XY.offset(4 * k).move(bd.Location((0.5 * k, 0.3 * k, 0)))):
                section()
        bd.loft()
    return p.part


def _extruded_spline():
    with bd.BuildPart() as p:
        with bd.BuildSketch():
            with bd.BuildLine():
                bd.Spline((0, 0), (3, 2), (6, 0))
                bd.Polyline((6, 0), (6, -3), (0, -3), (0, 0))
            bd.make_face()
        bd.extrude(amount=4)
    return p.part


PARTS = {
    "holed_box": lambda: bd.Box(20, 15, 10) - bd.Cylinder(3, 10),
    "filleted": lambda: bd.fillet(bd.Box(12, 10, 8).edges(), 2.0),
    "sphere": lambda: bd.Sphere(5),
    "torus": lambda: bd.Torus(6, 2),
    "revolved": _revolved,
    "revolved_spline": _revolved_spline,
    "lofted": lambda: _loft(lambda: bd.Rectangle(6, 4)),  # B-spline faces of degree (1, 2)
    "extruded_spline": _extruded_spline,
    "hollow": lambda: bd.Box(10, 10, 10) - bd.Box(6, 6, 6),
}


def lattices(shape, seed: int = 0):
    """The identity and a deformed 3x3x3 Bézier lattice (degree 2) over the part's box:
    twisted 20 degrees about z, then noise of 0.02 of the diagonal."""
    lat = identity_lattice(part_bounds(shape), (2, 2, 2), (3, 3, 3))
    cp = noise(twist(lat.control_points, lat.box, 2, 20.0), lat.box, 0.02, seed)
    return lat, Lattice(lat.degree, lat.knots, cp)


def c0_count(shape) -> int:
    """How many edge curves and face surfaces Open CASCADE calls ``GeomAbs_C0`` (what
    the argument analyzer's continuity test, run by FreeCAD's ``check(True)``, flags)."""
    from OCP.BRep import BRep_Tool
    from OCP.GeomAbs import GeomAbs_C0
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
    from OCP.TopoDS import TopoDS

    from ffd2step.occ_impl.inspection import subshapes

    edges = [TopoDS.Edge_s(e) for e in subshapes(shape, TopAbs_EDGE)]
    curves = [BRep_Tool.Curve_s(e, 0.0, 0.0) for e in edges if not BRep_Tool.Degenerated_s(e)]
    surfaces = [BRep_Tool.Surface_s(TopoDS.Face_s(f)) for f in subshapes(shape, TopAbs_FACE)]
    return sum(g.Continuity() == GeomAbs_C0 for g in curves + surfaces)


@pytest.mark.parametrize("name", sorted(PARTS))
def test_part_deformed_exactly(name, tmp_path):
    shape = PARTS[name]().wrapped
    _, lat = lattices(shape, seed=len(name))
    result = deform_part(shape, lat)
    assert is_valid(result.shape)
    path = tmp_path / f"{name}.step"
    write_part(result, path)
    check, back = check_part(shape, path, lat)
    assert check.valid
    assert check.file.free_edges == check.input.free_edges == 0
    assert check.file.solids == check.input.solids == 1
    assert check.points >= 10
    assert check.faces == {"BSplineSurface": sum(result.faces.values())}
    assert check.max_deviation <= POINT_REL * check.diagonal
    # C1 or better everywhere, as the input (arc chains, breakpoints at the input's continuity)
    assert c0_count(shape) == c0_count(result.shape) == c0_count(back) == 0


@pytest.mark.parametrize("name", sorted(PARTS))
def test_identity_keeps_area_and_volume(name):
    """The identity lattice gives the input's area and volume, to 1e-9, both shapes
    integrated adaptively. The extruded spline's area is compared by a 64x64 Gauss
    rule of its own: Open CASCADE's adaptive integration of its input face (a
    surface of linear extrusion) is 1e-5 off (29.887797 against the rule's
    29.8875106, which the deformed B-spline face gives to 1e-13)."""
    shape = PARTS[name]().wrapped
    identity, _ = lattices(shape)
    result = deform_part(shape, identity)
    a0, v0 = area_volume(shape, 1e-11)
    a1, v1 = area_volume(result.shape, 1e-11)
    assert v1 == pytest.approx(v0, rel=MEASURE_REL)
    if name == "extruded_spline":
        a0 = _gauss_area(shape)
    assert a1 == pytest.approx(a0, rel=MEASURE_REL)


def _gauss_area(shape) -> float:
    """The area of a shape whose faces are untrimmed rectangles in (u, v) (the
    extruded spline's: its spline face and planes), by a 64x64 Gauss rule per face."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepTools import BRepTools
    from OCP.gp import gp_Pnt, gp_Vec

    from ffd2step.occ_impl.inspection import faces_of

    x, w = np.polynomial.legendre.leggauss(64)
    total = 0.0
    for f in faces_of(shape):
        s = BRep_Tool.Surface_s(f)
        u0, u1, v0, v1 = BRepTools.UVBounds_s(f)
        if type(s).__name__ == "Geom_Plane":
            total += area_volume(f)[0]
            continue
        for xu, wu in zip(x, w):
            for xv, wv in zip(x, w):
                p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
                s.D1(u0 + (xu + 1) / 2 * (u1 - u0), v0 + (xv + 1) / 2 * (v1 - v0), p, du, dv)
                total += wu * wv * du.Crossed(dv).Magnitude() * (u1 - u0) * (v1 - v0) / 4
    return total


def test_inner_shell_is_kept(tmp_path):
    from OCP.TopAbs import TopAbs_SHELL

    from ffd2step.occ_impl.inspection import subshapes

    shape = PARTS["hollow"]().wrapped
    _, lat = lattices(shape)
    result = deform_part(shape, lat)
    assert len(subshapes(result.shape, TopAbs_SHELL)) == len(subshapes(shape, TopAbs_SHELL)) == 2
    write_part(result, tmp_path / "hollow.step")
    _, back = check_part(shape, tmp_path / "hollow.step", lat)
    assert len(subshapes(back, TopAbs_SHELL)) == 2
    a, v = area_volume(back, 1e-10)
    assert v > 0 and a > 0


def test_degree_above_25_is_refused_naming_the_face():
    """A loft from a rectangle to a circle has B-spline faces of degree 7 in u (Open
    CASCADE's ThruSections): under a degree-2 lattice (n = 6) that is 42, above Open
    CASCADE's 25, refused before anything is composed, every such face and edge
    counted."""
    shape = _loft(lambda: bd.Rectangle(8, 6), (lambda: bd.Circle(2.5),)).wrapped
    _, lat = lattices(shape)
    pattern = (
        r"3 of 7 faces and 0 of 15 edges .* degree 25 .*\(face 1 \(B-spline surface of degree 7x1\): degree 42 x 6"
    )
    with pytest.raises(DegreeError, match=pattern) as refusal:
        deform_part(shape, lat)
    # where the face is (its box's centre, the input's own numbers), and a degree that keeps it below
    near = [float(x) for x in re.search(r"degree 42 x 6, near \(([^)]*)\)", str(refusal.value)).group(1).split(",")]
    lo, hi = part_bounds(shape)
    assert np.all(near >= lo - 1e-9) and np.all(near <= hi + 1e-9)
    assert "a lattice of degree 1 or lower on each axis (degree 1 1 1) keeps them within it" in str(refusal.value)


@pytest.mark.parametrize("suffix", [".brep", ".iges"])
def test_brep_and_iges_are_read(suffix, tmp_path):
    from OCP.BRepTools import BRepTools
    from OCP.IGESControl import IGESControl_Writer

    shape = PARTS["holed_box"]().wrapped
    path = tmp_path / f"part{suffix}"
    if suffix == ".brep":
        assert BRepTools.Write_s(shape, str(path))
    else:
        writer = IGESControl_Writer("MM", 1)  # B-rep mode
        assert writer.AddShape(shape)
        writer.ComputeModel()
        assert writer.Write(str(path))
    read = read_part(path)
    _, lat = lattices(read)
    write_part(deform_part(read, lat), tmp_path / "out.step")
    check, _ = check_part(read, tmp_path / "out.step", lat)
    assert check.valid and check.file.free_edges == 0 and check.file.solids == 1
    assert check.max_deviation <= POINT_REL * check.diagonal


def test_shared_voron_part(tmp_path):
    """The smallest shared Voron part (Fusion 360: planes, cylinders, cones, a
    B-spline face; 49 faces) under the twisted noisy lattice."""
    if not SHARED_PART.exists():
        missing(f"{SHARED_PART} is absent (the shared CAD parts live in ../shared/parts)")
    shape = read_part(SHARED_PART)
    _, lat = lattices(shape)
    result = deform_part(shape, lat)
    assert sum(result.faces.values()) == 49
    path = tmp_path / "part.step"
    write_part(result, path)
    check, _ = check_part(shape, path, lat)
    assert check.valid and check.file.free_edges == 0 and check.file.solids == 1
    assert check.max_deviation <= POINT_REL * check.diagonal


def test_reading_refuses_other_suffixes(tmp_path):
    from ffd2step.errors import InputError

    path = Path(tmp_path / "part.obj")
    path.write_text("")
    with pytest.raises(InputError, match="not a CAD file"):
        read_part(path)


def test_faces_in_one_knot_box():
    """A 4x4x4 degree-2 lattice over a box has knot planes through its middle: every
    face of the box meets one; a small cylinder in a corner has all its faces in one."""
    from ffd2step.occ_impl.cad import faces_in_one_box

    big = bd.Box(10, 8, 6).wrapped
    lat = identity_lattice(np.array(bounding_box(big)), (2, 2, 2), (4, 4, 4))
    assert faces_in_one_box(big, lat) == {"Plane": [0, 6]}
    small = bd.Pos(-4, -3, -2) * bd.Cylinder(0.5, 1)
    assert faces_in_one_box(small.wrapped, lat) == {"CylindricalSurface": [1, 1], "Plane": [2, 2]}


def test_degree_above_25_is_fitted_with_approximate(tmp_path):
    """The same loft with an approximation tolerance: its three faces above degree 25
    fitted (degree 7 polynomial B-splines over the same parameters), named; the file
    valid and closed; the points sampled on the fitted faces (through the input's
    own surfaces, mapped by the lattice) within the tolerance, those on the others
    still exact."""
    from OCP.BRep import BRep_Tool

    from ffd2step.cad.approximate import APPROX_DEGREE
    from ffd2step.occ_impl.inspection import faces_of

    def surface_degrees_of(face):
        s = BRep_Tool.Surface_s(face)
        return (s.UDegree(), s.VDegree())

    shape = _loft(lambda: bd.Rectangle(8, 6), (lambda: bd.Circle(2.5),)).wrapped
    _, lat = lattices(shape)
    diag = float(np.linalg.norm(np.diff(np.array(bounding_box(shape)), axis=0)))
    for rel in (1e-3, 1e-7):
        tol = rel * diag
        result = deform_part(shape, lat, approximate=tol)
        assert [f.split(" (")[0] for f in result.fitted] == ["face 1", "face 2", "face 5"]
        assert result.fitted_faces == {"BSplineSurface": 3} and 0 < result.approximation_error <= tol / 2
        path = tmp_path / f"loft-{rel:g}.step"
        write_part(result, path)
        check, back = check_part(shape, path, lat, fitted=(result.fitted_face_indices, tol))
        assert check.valid and check.file.free_edges == 0 and check.file.solids == check.input.solids == 1
        assert check.max_deviation < POINT_REL * diag
        assert check.fitted_points >= 3 and 0 < check.fitted_deviation <= tol
        degrees = [surface_degrees_of(f) for f in faces_of(back)]
        assert max(max(d) for d in degrees) <= 25
        assert [degrees[i - 1] for i in sorted(result.fitted_face_indices)] == [(APPROX_DEGREE, APPROX_DEGREE)] * 3


def test_split_and_approximated(tmp_path):
    """The loft under a 4x4x4 lattice (degree 2): its faces split along the knot
    planes, and the pieces of the three faces above degree 25 fitted; the points of
    those input faces held to the tolerance, the rest exact; valid, closed, one solid."""
    shape = _loft(lambda: bd.Rectangle(8, 6), (lambda: bd.Circle(2.5),)).wrapped
    lat = identity_lattice(part_bounds(shape), (2, 2, 2), (4, 4, 4))
    lat = Lattice(lat.degree, lat.knots, noise(twist(lat.control_points, lat.box, 2, 20.0), lat.box, 0.02, 3))
    diag = float(np.linalg.norm(np.diff(np.array(bounding_box(shape)), axis=0)))
    tol = 1e-6 * diag
    result = deform_part(shape, lat, approximate=tol)
    assert result.split and result.fitted_face_indices == {1, 2, 5}
    assert sum(result.faces.values()) > 7 and result.fitted_faces["BSplineSurface"] >= 3
    path = tmp_path / "loft.step"
    write_part(result, path)
    check, _ = check_part(shape, path, lat, fitted=(result.fitted_face_indices, tol))
    assert check.valid and check.file.free_edges == 0 and check.file.solids == 1
    assert check.max_deviation < POINT_REL * diag and 0 < check.fitted_deviation <= tol


def test_degree_3_lattice_falls_back_to_quadratic_arcs(tmp_path):
    """A sphere under a degree-3 lattice: with the C1 (cubic) arcs its image would be
    18 x 27, above 25; it is built with quadratic arcs instead (12 x 18, C0 joins),
    exact, and says so."""
    shape = bd.Sphere(5).wrapped
    lat = identity_lattice(part_bounds(shape), (3, 3, 3), (4, 4, 4))
    lat = Lattice(lat.degree, lat.knots, noise(twist(lat.control_points, lat.box, 2, 20.0), lat.box, 0.02, 5))
    result = deform_part(shape, lat)
    assert result.quadratic_arcs and result.degrees["SphericalSurface"] == (12, 18)
    path = tmp_path / "sphere.step"
    write_part(result, path)
    check, _ = check_part(shape, path, lat, quadratic_arcs=True)
    assert check.valid and check.file.solids == 1 and check.max_deviation < POINT_REL * check.diagonal
    # a degree-2 lattice keeps the C1 arcs
    _, lat2 = lattices(shape)
    assert not deform_part(shape, lat2).quadratic_arcs
