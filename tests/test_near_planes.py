"""Vertices, edges and faces on knot planes and a hair (1e-12 to 1e-6 of the diagonal)
off them always give a valid closed exact solid, never an internal error (property
tests on convex hulls). Degree-1 axes have a stated limit (docs/design.md,
Tolerances): across their knot planes the lattice's gradient jumps, and a vertex d
off such a plane either counts as on it (the faces beside it then off by d times the
jump) or is cut off as a sliver about d wide; from about 1e-8 of the diagonal (unit
size) neither always holds in Open CASCADE, and verification refuses the file."""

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
    exponent = draw(st.sampled_from([7, 8, 9, 10, 11, 12, None]))  # None: exactly on the plane
    # degree 1 only where d times the gradient jump stays below Open CASCADE's confusion
    # (exponent e: 10^-(e+1) to 10^-e of the diagonal)
    min_degree = 2 if exponent is not None and exponent < 8 else 1
    return seed, exponent, min_degree, "region" if seed % 2 else "box"


@settings(max_examples=40, **SETTINGS)
@given(near_plane_hulls())
def test_near_knot_planes_always_a_valid_closed_exact_solid(tmp_path_factory, case):
    seed, exponent, min_degree, patches = case
    convert_and_check(tmp_path_factory, *hull_near_planes(seed, exponent, min_degree), patches)


@pytest.mark.xfail(
    strict=True,
    raises=ffd2step.VerificationError,
    reason="known limit (docs/design.md, Tolerances): at C^0 knot planes, points 1e-8 to 1e-7 off them or apart "
    "put faces off their edges by about Open CASCADE's confusion; verification refuses the file",
)
def test_a_known_limit_case_is_refused_not_passed(tmp_path_factory):
    hull, lattice = hull_near_planes(20, 7)
    assert min(lattice.degree) == 1
    convert_and_check(tmp_path_factory, hull, lattice, "box")


def convert_and_check(tmp_path_factory, hull, lattice, patches):
    mesh = ffd2step.load(hull)
    c = ffd2step.convert(mesh, lattice, patches=patches)
    rep = c.write_step(tmp_path_factory.mktemp("near") / "hull.step", samples=300)
    assert rep.passed, rep.failures
    assert rep.solids == 1 and rep.valid and rep.free_edges == 0
    assert rep.max_deviation <= 1e-7 * rep.bbox_diagonal  # the round-trip check's own bound


@pytest.mark.parametrize("scale", [1e-3, 1e3])
def test_tolerances_hold_in_a_scaled_frame(tmp_path_factory, scale):
    """The same world lattice in a frame whose axes are ``scale`` times the world's
    (local = world / scale): the core cuts in local coordinates, so its snap distance
    and floors are world lengths divided by the frame's smallest scale. Before that,
    3 of 20 (1e-3) and 8 of 20 (1e3) of these failed verification."""
    from ffd2step.frame import Frame
    from ffd2step.lattice import Lattice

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
    other side (it now goes halfway, ``edges.point_images``)."""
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
