"""Cutting by knot planes (paper Sect. 3.2) and grouping (Sect. 3.3.2)."""

import numpy as np
import pytest
from conftest import random_lattice, shared_mesh, unit_cube
from invariants import assert_cut_invariants

from ffd2step import load
from ffd2step.core import pipeline
from ffd2step.core.cutting import cut
from ffd2step.geometry import polygons as pg
from ffd2step.geometry.lattice import identity_lattice


def run_cut(mesh, lattice):
    from ffd2step.core.local import run_tolerances

    return cut(mesh.vertices, mesh.indices, mesh.offsets, lattice, run_tolerances(mesh, lattice))


def test_paper_table2_fig7_cube(cube_mesh):
    """Table 2, Fig. 7 row: 12 triangles, degree 2x2x2, 4x4x4 lattice: 36 sub-polygons, 24 patches."""
    lat = random_lattice(cube_mesh, amplitude=0.05, seed=1)
    r = pipeline.run(cube_mesh, lat, patches="box")
    assert r.cut.count == 36
    assert r.faces.groups.count == 24
    assert r.face_count == 24
    assert_cut_invariants(r.cut, lat, closed=True, diag=cube_mesh.diagonal, mesh=cube_mesh)


def test_area_is_preserved(cube_mesh):
    lat = identity_lattice(cube_mesh.bounds, (2, 2, 2), (5, 6, 7))
    cm = run_cut(cube_mesh, lat)
    area = 0.5 * np.linalg.norm(pg.newell_normals(cm.vertices, cm.indices, cm.offsets), axis=1).sum()
    assert area == pytest.approx(6.0, rel=1e-14)


def test_vertices_edges_faces_on_knot_planes():
    """A mesh whose vertices, edges and faces lie in knot planes (Fig. 4b, Fig. 5)."""
    # a 2x2x2 grid of cubes' worth of vertices: a cube of side 2 with its mid-planes as knots,
    # triangulated with vertices on the mid-planes (edges and faces lie in knot planes)
    import trimesh

    m = trimesh.creation.box(extents=(2, 2, 2))
    m = m.subdivide().subdivide()
    m.apply_translation((1, 1, 1))
    mesh = load(m)
    lat = identity_lattice(mesh.bounds, (2, 2, 2), (4, 4, 4))  # knots at 0, 1, 2
    assert np.isin(mesh.vertices, [0.0, 0.5, 1.0, 1.5, 2.0]).all()
    cm = run_cut(mesh, lat)
    assert_cut_invariants(cm, lat, closed=True, diag=mesh.diagonal, mesh=mesh)
    # nothing to cut: the knot planes only run along existing edges
    assert cm.count == mesh.polygon_count


def test_faces_inside_knot_plane_go_to_one_box():
    # a flat square lying in the knot plane z = 0.5 of a unit box lattice
    v = np.array([[0, 0, 0.5], [1, 0, 0.5], [1, 1, 0.5], [0, 1, 0.5]], float)
    mesh = load(v, [[0, 1, 2, 3]])
    lat = identity_lattice(np.array([[0, 0, 0], [1, 1, 1]]), (2, 2, 2), (4, 4, 4))
    cm = run_cut(mesh, lat)
    assert cm.count == 4  # cut by the x and y mid-planes only
    assert len(np.unique(cm.box[:, 2])) == 1
    assert_cut_invariants(cm, lat, closed=False, diag=mesh.diagonal, mesh=mesh)


def test_vertex_a_hair_off_a_knot_plane_is_snapped():
    """A vertex 1e-12 off the plane x = 0.5 must not produce a sliver."""
    v = np.array([[0.5 + 1e-12, 0.0, 0.0], [1.0, 0.2, 0.0], [0.0, 1.0, 0.0]], float)
    mesh = load(v, [[0, 1, 2]])
    lat = identity_lattice(np.array([[0, 0, -1], [1, 1, 1]]), (2, 2, 2), (4, 4, 4))
    cm = run_cut(mesh, lat)
    assert_cut_invariants(cm, lat, closed=False, diag=mesh.diagonal, mesh=mesh)
    e = pg.directed_edges(cm.indices, cm.offsets)
    length = np.linalg.norm(cm.vertices[e[:, 1]] - cm.vertices[e[:, 0]], axis=1)
    assert length.min() > 1e-6


def test_a_crossing_through_two_corners_a_hair_apart_splits_along_one_chord():
    """A convex polygon whose crossing of a plane runs through two neighbouring
    corners a hair to either side of it (both counted as on it) and a cut point on
    another edge: the edge between the two corners goes to one piece only. It went
    to both pieces (a directed edge twice in the cut mesh: an open seam in the solid,
    found on the near-plane hulls)."""
    h = 1e-6  # inside the plane's band (3 snap distances)
    v = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5 + h, 1.0, 0.0], [0.5 - h, 1.0, 0.0]])
    mesh = load(v, [[0, 1, 2, 3]])
    lat = identity_lattice(np.array([[0, 0, -1], [1, 1, 1]]), (2, 2, 2), (4, 3, 3))  # one interior plane, x = 0.5
    cm = run_cut(mesh, lat)
    assert cm.count == 2
    assert_cut_invariants(cm, lat, closed=False, diag=mesh.diagonal, mesh=mesh)
    area = 0.5 * np.linalg.norm(pg.newell_normals(cm.vertices, cm.indices, cm.offsets), axis=1)
    assert area.sum() == pytest.approx(0.5 * (1.0 + 2 * h), rel=1e-12)


def test_plane_bands_narrow_only_at_c0_planes_with_a_gradient_jump():
    """At a C^0 knot plane a point counted as on it is off its image by d times the
    jump of the gradient: the band there is KINK_ERROR / jump (floored), elsewhere the
    full band; a kink of known size (a degree-1 x axis bent at x = 0.5) gives it."""
    from ffd2step import tolerances as tol
    from ffd2step.geometry.knot_planes import plane_bands
    from ffd2step.geometry.lattice import Lattice

    box = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    lengths = tol.RunTolerances.of(1.0, 1.0)  # unit size, unit frame
    snap = lengths.local_snap
    assert snap == 1e-6
    full = tol.PLANE_BAND_FACTOR * snap
    for degree in [(2, 2, 2), (1, 1, 1)]:
        lat = identity_lattice(box, degree, tuple(k + 2 for k in degree))
        assert all(np.all(b == full) for b in plane_bands(lat, lengths))  # no jump, no narrowing
    lat = identity_lattice(box, (1, 2, 2), (3, 4, 4))
    cp = np.array(lat.control_points)
    jump = 2.0  # y moves by 1 over the second half of x: dF/dx jumps by (0, 2, 0) at x = 0.5
    cp[2, :, :, 1] += 0.5 * jump * 0.5 * 2
    bent = Lattice(lat.degree, lat.knots, cp)
    bands = plane_bands(bent, lengths)
    assert bands[0][1] == pytest.approx(max(tol.KINK_ERROR / jump, tol.WELD_FLOOR_FACTOR * tol.OCC_CONFUSION))
    assert bands[0][1] < full and bands[0][0] == full and bands[0][2] == full
    assert np.all(bands[1] == full) and np.all(bands[2] == full)
    assert tol.WELD_FLOOR_FACTOR * tol.OCC_CONFUSION <= bands[0][1]  # the weld does not undo the slivers
    # a vertex beyond the narrow band is cut off as a sliver, not counted as on the plane
    d = 2 * bands[0][1]
    v = np.array([[0.5 - d, 0.1, 0.1], [0.9, 0.2, 0.1], [0.1, 0.4, 0.1]], float)  # inside y, z < 0.5
    mesh = load(v, [[0, 1, 2]])
    cm = cut(mesh.vertices, mesh.indices, mesh.offsets, bent, lengths)
    assert_cut_invariants(cm, bent, closed=False, diag=mesh.diagonal, mesh=mesh)
    straight = cut(mesh.vertices, mesh.indices, mesh.offsets, lat, lengths)

    def on_plane(c):
        return int(np.count_nonzero(c.vertices[c.input_vertex_count :, 0] == 0.5))

    assert on_plane(cm) == 2  # both edges from the vertex cross x = 0.5, d from it and beyond
    assert on_plane(straight) == 1  # without the kink it counts as on the plane: one crossing


def test_slivers():
    """Long thin triangles crossing many knot planes."""
    rng = np.random.default_rng(5)
    v = np.concatenate([rng.uniform(0, 1, (40, 3)), rng.uniform(0, 1, (40, 3))])
    v[40:] = v[:40] + 1e-4 * rng.normal(size=(40, 3))  # near-duplicates of the first 40
    f = np.stack([np.arange(40), np.roll(np.arange(40), 1), 40 + np.arange(40)], axis=1)
    mesh = load(np.clip(v, 0, 1), f)
    lat = identity_lattice(mesh.bounds, (3, 2, 2), (9, 8, 7))
    cm = run_cut(mesh, lat)
    assert_cut_invariants(cm, lat, closed=False, diag=mesh.diagonal, mesh=mesh)


@pytest.mark.parametrize("name", ["fandisk", "rocker-arm", "suzanne", "cow", "teapot"])
def test_shared_meshes_through_the_core(name):
    mesh = load(shared_mesh(name))
    lat = random_lattice(mesh, counts=(6, 6, 6), amplitude=0.02, seed=2)
    r = pipeline.run(mesh, lat)
    assert_cut_invariants(r.cut, lat, closed=bool(mesh.closed.all()), diag=mesh.diagonal, mesh=mesh)
    st = r.statistics()
    assert st["sub_polygons"] >= mesh.polygon_count
    assert st["faces"] >= st["patches"] > 0
    if name in ("fandisk", "rocker-arm", "cow"):
        assert mesh.closed.all()


def test_groups_drop_interior_edges_and_keep_holes(samples_dir):
    """The bracket's base has a hole: with one knot box (a Bezier lattice) its top is
    one face with one outer loop and one hole (a clockwise loop in (σ, τ))."""
    mesh = load(samples_dir / "bracket.obj")
    lat = identity_lattice(mesh.bounds, (2, 2, 2), (3, 3, 3))
    r = pipeline.run(mesh, lat)
    holes = ~r.faces.loops.outer
    assert holes.sum() == 2  # top and bottom of the base
    # every group is one face here, and every loop has no interior (shared) edge
    assert r.face_count == r.faces.groups.count
    key = r.edges.loop_edge
    assert len(np.unique(key)) * 2 == len(key)  # each edge on two faces' loops, closed solid


def test_cube_faces_in_single_box_are_single_faces():
    mesh = load(unit_cube())
    lat = identity_lattice(mesh.bounds, (2, 2, 2), (3, 3, 3))
    r = pipeline.run(mesh, lat)
    assert r.cut.count == 12 and r.faces.groups.count == 6 and r.face_count == 6


def test_a_cut_mesh_that_is_not_conforming_is_an_internal_error(monkeypatch, cube_mesh):
    """The cut's guarantee is checked as it runs: a directed edge in two pieces (as the
    crossing through two corners on a plane once made) is a bug, exit 3, not a file
    that verification refuses later."""
    from ffd2step.core import cutting
    from ffd2step.errors import InternalError

    real = cutting._cut_axis

    def doubled(*args):
        verts, indices, offsets, slab, parent, ends = real(*args)
        first = indices[offsets[0] : offsets[1]]
        offsets = np.append(offsets, offsets[-1] + len(first))
        indices = np.concatenate([indices, first])
        return verts, indices, offsets, np.append(slab, slab[0]), np.append(parent, parent[0]), ends

    monkeypatch.setattr(cutting, "_cut_axis", doubled)
    with pytest.raises(InternalError, match="not conforming"):
        run_cut(cube_mesh, random_lattice(cube_mesh, amplitude=0.05, seed=1))


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
def test_the_weld_joins_edges_by_their_world_length(scale):
    """Edges under 1.5 confusions in the world are joined, longer ones kept, whatever
    the frame's scale (local lengths times ``axes``); cut points go to the centroid,
    an input vertex stays."""
    from ffd2step import tolerances as tol
    from ffd2step.core.cutting import weld_short_edges
    from ffd2step.geometry.box_frame import Frame
    from ffd2step.geometry.lattice import Lattice

    floor = tol.RunTolerances.of(1.0, scale).weld
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 0.5, 0], [1, 0.5 + 0.9 * floor, 0], [0, 1, 0]]) / scale
    v = np.vstack([v, v[3] + [0, 1.2 * floor / scale, 0]])  # 1.2 floor from point 3: kept
    idx, off = pg.from_lists([[0, 1, 2, 3, 5, 4]])
    lat0 = identity_lattice(np.array([[0.0, 0, 0], [2, 2, 2]]) / scale, (1, 1, 1), (2, 2, 2))
    lat = Lattice(lat0.degree, lat0.knots, lat0.control_points, frame=Frame(origin=np.zeros(3), axes=scale * np.eye(3)))
    on_edge = np.full((len(v), 2), -1)  # no cut point's edge known: no apex, the centroid
    lengths = tol.RunTolerances.of(1.0, scale)
    verts, indices, offsets, kept = weld_short_edges(v, idx, off, lat, 2, on_edge, lengths)
    assert indices.tolist() == [0, 1, 2, 5, 4] and kept.tolist() == [0]
    assert verts[2, 0] == v[2, 0] and verts[2, 1] == pytest.approx(0.5 * (v[2, 1] + v[3, 1]), rel=1e-15)
    verts, indices, offsets, kept = weld_short_edges(v, idx, off, lat, 3, on_edge, lengths)  # 2 an input
    assert indices.tolist() == [0, 1, 2, 5, 4] and np.array_equal(verts[2], v[2])


@pytest.mark.parametrize(("jump", "joined"), [(0.5, True), (2.0, False)])
def test_the_apex_kink_counts_each_cut_point_s_own_plane(jump, joined):
    """A cluster can hold cut points of two planes: P1 on x = 0.5, P2 on y = 0.5,
    0.85e-7 apart, said to be cut on edges from the vertex A, 2e-7 off each plane
    (degree 1 in x and y, the gradient jumping by ``jump`` across both), in a piece
    beyond both planes: points given to the apex rule directly, not made by a cut
    (whose edges from one vertex cross two planes that close only in a needle
    fan). No axis is shared
    by the whole cluster, but each point's move to A puts it 2e-7 x jump off its
    true image: half of that (the vertex goes between its faces) is under a
    confusion for a jump of 0.5, so they join into A; over it for 2, so they stay."""
    from ffd2step.core.cutting import _apex_of_clusters
    from ffd2step.geometry.lattice import Lattice
    from ffd2step.tolerances import OCC_CONFUSION, WELD_FLOOR_FACTOR

    lat = identity_lattice(np.array([[0.0, 0, 0], [1, 1, 1]]), (1, 1, 2), (3, 3, 4))
    cp = np.array(lat.control_points)
    cp[2, :, :, 1] += 0.5 * jump  # dF/dx jumps by `jump` at x = 0.5
    cp[:, 2, :, 0] += 0.5 * jump  # dF/dy at y = 0.5
    bent = Lattice(lat.degree, lat.knots, cp)
    d = 2e-7
    verts = np.array(
        [
            [0.5 + d, 0.5 + d, 0.5],  # A, an input vertex
            [0.3, 0.6, 0.5],  # B1
            [0.6, 0.3, 0.5],  # B2
            [0.5, 0.5 + 0.6e-7, 0.5],  # P1, on x = 0.5, cut on A-B1
            [0.5 + 0.6e-7, 0.5, 0.5],  # P2, on y = 0.5, cut on A-B2
        ]
    )
    on_edge = np.array([[-1, -1], [-1, -1], [-1, -1], [0, 1], [0, 2]])
    idx, off = pg.from_lists([[3, 4, 2, 1]])
    out = _apex_of_clusters(verts, idx, off, bent, 3, on_edge, WELD_FLOOR_FACTOR * OCC_CONFUSION, 1e-6)
    if joined:
        assert np.array_equal(out[3:], verts[[0, 0]])
    else:
        assert np.array_equal(out, verts)


def test_cut_points_around_a_vertex_join_into_it():
    """A cone's apex 2e-7 off a C^0 plane (x = 0.5 of a degree-1 axis whose gradient
    jumps by 0.5 there), outside the plane's band: its three edges cross the plane
    1e-6 of their length from it, the crossings 1e-7 apart, and the weld joins them
    into the apex, which is on every polygon's plane (their centroid is not: a hull's
    polygon narrower than that move turned over, an internal error), since the
    apex's kink error, 2e-7 x 0.5 / 2, is under a confusion. The cone's
    tip beyond the plane is gone; the pieces on the other side take the apex."""
    from ffd2step.core.cutting import cut
    from ffd2step.geometry.knot_planes import plane_bands
    from ffd2step.geometry.lattice import Lattice
    from ffd2step.tolerances import RunTolerances

    lat = identity_lattice(np.array([[0.0, 0, 0], [1, 1, 1]]), (1, 2, 2), (3, 4, 4))
    cp = np.array(lat.control_points)
    cp[2, :, :, 1] += 0.25  # dF/dx jumps by 0.5 at x = 0.5
    bent = Lattice(lat.degree, lat.knots, cp)
    d = 2e-7
    assert plane_bands(bent, RunTolerances.of(1.0, 1.0))[0][1] < d
    apex = [0.5 + d, 0.5, 0.5]
    base = [[0.3, 0.5 - 0.04, 0.5 - 0.03], [0.3, 0.5 + 0.05, 0.5 - 0.02], [0.3, 0.5, 0.5 + 0.05]]
    v = np.array([apex, *base])
    idx, off = pg.from_lists([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])
    pieces = cut(v, idx, off, bent, RunTolerances.of(1.0, 1.0))
    corners = pieces.vertices[pieces.indices]
    source = pieces.source[pg.polygon_of_corner(pieces.offsets)]
    normals = pg.newell_normals(v, idx, off)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    off_plane = np.abs(np.einsum("ij,ij->i", corners - v[idx[off[source]]], normals[source]))
    assert off_plane.max() < 1e-16
    on_apex = np.nonzero(np.all(corners == v[0], axis=1))[0]
    boxes = pieces.box[pg.polygon_of_corner(pieces.offsets)[on_apex], 0]
    assert set(boxes.tolist()) == {1}
    near = np.linalg.norm(corners - v[0], axis=1)
    assert not np.any((near > 0) & (near < 1e-6))  # no crossing left beside it
