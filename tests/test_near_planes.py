"""Vertices, edges and faces on knot planes and a hair (1e-13 to 1e-6 of the diagonal)
off them always give a valid closed exact solid, never an internal error (property
tests on convex hulls, every lattice degree from 1 to 3). Degree-1 axes are the hard
case (docs/design.md, Tolerances): across their knot planes the lattice's gradient
jumps, so a vertex d off such a plane either counts as on it (the faces beside it
then apart by d times the jump) or is cut off as a sliver about d wide, whose cut
points Open CASCADE may not hold apart."""

import numpy as np
import pytest
from hulls import hull_near_planes
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ffd2step

SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def near_plane_hulls(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    # exponent e: 10^-(e+1) to 10^-e of the diagonal off the planes; None: exactly on them
    exponent = draw(st.sampled_from([6, 7, 8, 9, 10, 11, 12, None]))
    return seed, exponent, 1, "region" if seed % 2 else "box"


@pytest.mark.slow
@settings(max_examples=60, **SETTINGS)
@given(near_plane_hulls())
def test_near_knot_planes_always_a_valid_closed_exact_solid(tmp_path_factory, case):
    seed, exponent, min_degree, patches = case
    convert_and_check(tmp_path_factory, *hull_near_planes(seed, exponent, min_degree), patches)


def convert_and_check(tmp_path_factory, hull, lattice, patches):
    mesh = ffd2step.load(hull)
    c = ffd2step.convert(mesh, lattice, patches=patches)
    rep = c.write_step(tmp_path_factory.mktemp("near") / "hull.step", samples=300)
    assert rep.passed, rep.failures
    assert rep.solids == 1 and rep.valid and rep.free_edges == 0
    assert rep.max_deviation <= 1e-7 * rep.bbox_diagonal  # the round-trip check's own bound


@pytest.mark.slow
@pytest.mark.parametrize("scale", [1e-3, 1e3])
def test_tolerances_hold_in_a_scaled_frame(tmp_path_factory, scale):
    """The same world lattice in a frame whose axes are ``scale`` times the world's
    (local = world / scale): the core cuts in local coordinates, so its snap distance
    and floors are world lengths divided by the frame's smallest scale. Before that,
    3 of 20 (1e-3) and 8 of 20 (1e3) of these failed verification."""
    from ffd2step.geometry.box_frame import Frame
    from ffd2step.geometry.lattice import Lattice

    for seed in range(10):
        hull, lat = hull_near_planes(seed, 6, 2)
        frame = Frame(origin=np.zeros(3), axes=scale * np.eye(3))
        scaled = Lattice(lat.degree, tuple(np.asarray(t) / scale for t in lat.knots), lat.control_points, frame=frame)
        assert frame.min_scale == pytest.approx(scale)
        for patches in ("box", "region"):
            convert_and_check(tmp_path_factory, hull, scaled, patches)


@pytest.mark.parametrize(
    "seed, exponent, min_degree, patches",
    [
        (14, 6, 1, "box"),  # a crossing through two corners a hair to either side of a plane: an open seam
        (27, 6, 1, "region"),  # a sliver first in the shell: the reader turned the solid inside out
        (29, 6, 1, "box"),  # two cut points 9e-8 apart welded into one of them: a corner off its plane
        (20, 6, 2, "box"),  # the same at 4e-7, welded (then up to 10 confusions): a corner 2e-7 off its plane
        (17, 7, 1, "box"),  # two input vertices 1.3e-7 apart: an edge Open CASCADE collapses
        (34, 7, 1, "box"),  # a vertex 1.1e-7 off a C^0 plane counted as on it: faces 1e-7 off the vertex
        (11, 6, 1, "box"),  # two cut points joined into their centroid, off a polygon's plane: its face
        (36, 6, 1, "box"),  # 1.4e-7 (11) and 1.5e-7 (36) off the vertex, the lattice's value there
        (20, 7, 1, "box"),  # a sliver 1.7e-7 wide whose surface the reader made periodic
        (20, 7, 1, "region"),  # the same in region mode
        (71, 6, 1, "box"),  # cut points joined into their centroid turned a sliver over: an internal error
        (58, 7, 1, "region"),  # an uncut plane crossed a sliver's two edges 6.5e-8 apart: B-rep vertices that close
        (233, 7, 1, "region"),  # the join into the apex folded a piece onto a line: an internal error
        (285, 6, 1, "region"),  # an uncut plane 5.5e-8 from a corner on it: a B-rep vertex that close
        (1223, 6, 1, "region"),  # a moved point's edge off one face's plane: the reader re-made its pcurve
        (418, 6, 1, "box"),  # the centroid left faces 1.04e-7 off a vertex; the apex's kink is 9.4e-8
        (336, 6, 1, "box"),  # a flat hull 2.2e-6 thick: 12-13 digits in the file moved its volume by 9e-9
        (336, 7, 1, "region"),  # the same 2.2e-7 thick, by 2e-8
    ],
)
def test_near_plane_regressions(tmp_path_factory, seed, exponent, min_degree, patches):
    """Hulls that failed verification for a fault of ffd2step, not a limit of Open
    CASCADE: (14) the cut gave both pieces of a polygon the edge between two corners
    counted as on one plane (cutting, step 3); (27) the shell's first face was a
    sliver, from which Open CASCADE's STEP reader orients a solid (``CoreResult.
    shape_face_order`` now puts the largest face first); (29, 20) the weld joined
    points up to 10 confusions apart into one of them, moving the corners of the
    polygons the others were on off their planes (it now joins only what the reader
    would collapse, into their centroid); (17) the input itself had an edge shorter
    than the reader keeps (cleaning now joins its ends); (34) the B-rep vertex of a
    point counted as on a C^0 plane was the lattice there, 1e-7 off the faces of the
    other side (it now goes halfway, ``edges.point_images``); (11, 36) a point the
    weld moved lies off the plane of a polygon it is a corner of, and its vertex was
    the lattice's value there, not between its faces' (it now is); (20) a face whose
    parameter rectangle was thinner than a confusion in space: the reader took its
    surface as closed and made it periodic (``faces.widen_thin_rectangles``). Before
    these two fixes those four were the known limit, refused by verification. (71)
    three cut points around a vertex a hair off a C^0 plane were joined into their
    centroid, off a sliver's plane by more than its width, which turned it over
    ("a hole without an outer loop", exit 3): they now join into the vertex, on
    every plane (``cutting._apex_of_clusters``); (58) in region mode a plane that
    does not cut a sliver crossed its two long edges 6.5e-8 apart, and the B-rep
    edges split there left two vertices that close: such a plane now cuts the
    piece, and the weld joins the chord's ends (``cutting._short_chords``); (285) the
    same where the chord runs from a corner on the plane, 5.5e-8 long; (233) the
    join into the apex folded a piece onto a line, three corners kept (it is not
    done there: ``cutting._folded_flat``); (1223) the curve of an edge from a point
    the weld moved followed the edge off one face's plane, 1.3e-7 from it (it is now
    the mean of the edge as each face sees it); (418) the apex was refused for a
    kink of 9.4e-8 over an allowance of 0.75 confusion, and the centroid left the
    faces 1.04e-7 off the vertex (the allowance is now a confusion); (336) a hull
    all of whose vertices lie within 1e-6 of one knot plane, a solid 2.2e-6 thick:
    the 12 or 13 digits Open CASCADE writes moved its volume by 9e-9 (relative)
    in the file (every real is now written with 17, ``occ_impl/step.py``)."""
    convert_and_check(tmp_path_factory, *hull_near_planes(seed, exponent, min_degree), patches)


def test_each_shell_starts_with_a_large_face():
    """The first face is the largest by the core's measure (its corners' images), so
    about the largest, never a sliver (it was one of 2e-13 here)."""
    hull, lattice = hull_near_planes(27, 6)
    c = ffd2step.convert(ffd2step.load(hull), lattice, patches="region")
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    from ffd2step.occ_impl import faces_of

    def area(face):
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(face, props)
        return props.Mass()

    areas = [area(f) for f in faces_of(c.shape)]
    assert areas[0] >= 0.5 * max(areas)


def vertex_face_gap(shape) -> float:
    """The largest distance, over every face and every end of an edge on it, between
    the vertex there and the face's surface at the end of the edge's pcurve, all
    evaluated by Open CASCADE: its reader re-makes the pcurves of a face where that
    exceeds the vertex's tolerance (a confusion), and the face's area changes."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp, TopExp_Explorer
    from OCP.TopoDS import TopoDS

    from ffd2step.occ_impl import faces_of

    worst = 0.0
    for face in faces_of(shape):
        surface = BRep_Tool.Surface_s(face)
        ex = TopExp_Explorer(face, TopAbs_EDGE)
        while ex.More():
            edge = TopoDS.Edge_s(ex.Current())
            pcurve = BRep_Tool.CurveOnSurface_s(edge, face, 0.0, 0.0)
            ends = (
                (pcurve.FirstParameter(), TopExp.FirstVertex_s(edge)),
                (pcurve.LastParameter(), TopExp.LastVertex_s(edge)),
            )
            for t, vertex in ends:
                uv = pcurve.Value(t)
                worst = max(worst, surface.Value(uv.X(), uv.Y()).Distance(BRep_Tool.Pnt_s(vertex)))
            ex.Next()
    return worst


@pytest.mark.slow
@pytest.mark.parametrize("patches", ["box", "region"])
def test_every_vertex_lies_on_its_faces(patches):
    """On the degree-1 hulls 1e-8 to 1e-6 of the diagonal off knot planes, every
    vertex lies within a confusion of every face through it: 1.5e-7 off (2 of 80 in
    box mode) before a moved point's vertex went between its faces."""
    from ffd2step import tolerances as tol

    worst = 0.0
    for exponent in (6, 7):
        for seed in range(40):
            hull, lattice = hull_near_planes(seed, exponent)
            c = ffd2step.convert(ffd2step.load(hull), lattice, patches=patches)
            worst = max(worst, vertex_face_gap(c.shape))
    assert worst < tol.OCC_CONFUSION


def test_no_surface_reads_back_periodic(tmp_path):
    """A sliver face 1.7e-7 wide (hull 20, a degree-1 lattice): its surface was
    thinner than a confusion, the reader took it as closed and made it periodic, and
    the face's area changed by a quarter. Its rectangle is now widened to
    ``THIN_RECTANGLE_FACTOR`` confusions: no surface reads back periodic."""
    from OCP.BRep import BRep_Tool

    from ffd2step.occ_impl import faces_of, read_step

    hull, lattice = hull_near_planes(20, 7)
    c = ffd2step.convert(ffd2step.load(hull), lattice, patches="box")
    c.write_step(tmp_path / "hull.step", samples=100)
    for face in faces_of(read_step(tmp_path / "hull.step")):
        surface = BRep_Tool.Surface_s(face)
        assert not surface.IsUPeriodic() and not surface.IsVPeriodic()


def test_thin_rectangles_are_widened_about_their_centres():
    """Every side of a face's parameter rectangle is at least ``RunTolerances.local_thin_side`` long
    in space; a thinner one grows about its centre, the others stay bit for bit; at
    the lattice's box it grows inward only."""
    from ffd2step.core import pipeline
    from ffd2step.core.faces import widen_thin_rectangles
    from ffd2step.core.local import run_tolerances

    rect = np.array([[0.0, 1.0, 0.0, 1e-8], [0.0, 1.0, 2.0, 3.0], [5.0, 5.0 + 1e-9, -1.0, 1.0]])
    a = np.array([[1.0, 0, 0], [2.0, 0, 0], [0.0, 0.5, 0.0]])
    b = np.array([[0.0, 1.0, 0], [0.0, 1.0, 0], [0.0, 0.0, 2.0]])
    everywhere = np.tile(np.array([[-np.inf] * 3, [np.inf] * 3]), (3, 1, 1))
    out = widen_thin_rectangles(rect, np.zeros((3, 3)), a, b, 1e-5, (everywhere, everywhere))
    sides = (out[:, [1, 3]] - out[:, [0, 2]]) * np.linalg.norm(np.stack([a, b], axis=1), axis=2)
    assert np.all(sides >= 1e-5 - 1e-14)  # rounding of coordinates up to 5
    np.testing.assert_allclose(out[:, [0, 2]] + out[:, [1, 3]], rect[:, [0, 2]] + rect[:, [1, 3]], rtol=0, atol=1e-15)
    assert np.array_equal(out[1], rect[1]) and np.array_equal(out[0, :2], rect[0, :2])
    assert np.array_equal(out[2, 2:], rect[2, 2:])

    # a rectangle 1e-8 tall whose top is the box's top face (y = 1) grows downward
    box = np.array([[0.0, 0, 0], [1, 1, 1]])
    top = widen_thin_rectangles(
        np.array([[0.2, 0.8, 1 - 1e-8, 1.0]]), np.zeros((1, 3)), a[:1], b[:1], 1e-5, (box[None], box[None])
    )
    assert top[0, 3] == 1.0 and top[0, 2] == pytest.approx(1 - 1e-5, abs=1e-15)

    hull, lattice = hull_near_planes(20, 7)  # a sliver 1.7e-7 wide
    r = pipeline.run(ffd2step.load(hull), lattice, patches="box")
    _, du, dv = r.faces.groups.sides()
    shortest = np.minimum(np.linalg.norm(du, axis=1), np.linalg.norm(dv, axis=1))
    assert shortest.min() >= run_tolerances(r.mesh, lattice).local_thin_side - 1e-15  # rounding of unit coordinates
    assert np.sum(shortest < 1e-3) >= 1  # the sliver's, widened
