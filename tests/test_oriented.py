"""Oriented lattices (a rotated or sheared box): the core works in the lattice's
local coordinates, the images stay in world coordinates. Checked from the input:
points sampled on the input polygons in world coordinates, mapped through
``Lattice.deform`` directly, lie on the faces read back from the file."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import SAMPLES, run, shared_mesh

import ffd2step
from ffd2step.geometry import polygons as pg
from ffd2step.geometry.box_frame import Frame, rotated_box
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.io.lattice_json import read_lattice
from ffd2step.occ_impl import read_step
from ffd2step.occ_impl.inspection import FaceLocator


def world_samples(mesh, count: int, seed: int) -> np.ndarray:
    """(count, 3) points on the input polygons, area-weighted, in world coordinates."""
    rng = np.random.default_rng(seed)
    tri = mesh.triangles()
    v = mesh.vertices
    area = 0.5 * np.linalg.norm(np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]]), axis=1)
    t = rng.choice(len(tri), size=count, p=area / area.sum())
    r1, r2 = rng.random(count), rng.random(count)
    flip = r1 + r2 > 1
    r1, r2 = np.where(flip, 1 - r1, r1), np.where(flip, 1 - r2, r2)
    a = v[tri[t, 0]]
    return a + r1[:, None] * (v[tri[t, 1]] - a) + r2[:, None] * (v[tri[t, 2]] - a)


def oriented_lattice(mesh, frame: Frame, amplitude: float, seed: int, counts=(4, 4, 4)) -> Lattice:
    """A lattice in ``frame`` around the whole mesh, control points moved at random
    (in world coordinates) by up to ``amplitude`` of the diagonal."""
    local = frame.to_local(mesh.vertices[np.unique(mesh.indices)])
    lat0 = identity_lattice(np.array([local.min(axis=0), local.max(axis=0)]), (2, 2, 2), counts, frame=frame)
    rng = np.random.default_rng(seed)
    cp = lat0.control_points + rng.uniform(-1, 1, lat0.control_points.shape) * amplitude * mesh.diagonal
    return Lattice(lat0.degree, lat0.knots, cp, frame=frame)


def sheared_frame(seed: int) -> Frame:
    rng = np.random.default_rng(seed)
    axes = np.eye(3) + rng.uniform(-0.4, 0.4, (3, 3))
    return Frame(origin=rng.uniform(-1, 1, 3), axes=axes)


def convert_checked(tmp_path, mesh, lattice, patches="region"):
    c = ffd2step.convert(mesh, lattice, patches=patches)
    path = tmp_path / f"oriented-{patches}.step"
    rep = c.write_step(path, samples=400)
    assert rep.passed and rep.valid and rep.free_edges == 0, rep.failures
    assert rep.solids == int(mesh.closed.sum())
    shape = read_step(path)
    pts = lattice.deform(world_samples(mesh, 300, seed=1))
    dist = FaceLocator(shape).distances(pts, pad=1e-6 * rep.bbox_diagonal)
    assert dist.max() <= 1e-10 * rep.bbox_diagonal, dist.max()
    return c, rep


def test_a_rotated_identity_lattice_gives_the_input_back(tmp_path):
    mesh = ffd2step.load(SAMPLES / "bracket.obj")
    frame, bounds = rotated_box((20, 35, -10), points=mesh.vertices[np.unique(mesh.indices)])
    assert not frame.is_identity
    c, rep = convert_checked(tmp_path, mesh, identity_lattice(bounds, (2, 2, 2), (4, 4, 4), frame=frame))
    area, volume = c.area_volume()
    assert area == pytest.approx(5120.0, rel=1e-12) and volume == pytest.approx(11040.0, rel=1e-12)
    # the corners are where they were
    shape = read_step(tmp_path / "oriented-region.step")
    corners = mesh.vertices[np.unique(mesh.indices)]
    assert FaceLocator(shape).distances(corners, pad=1e-6).max() <= 1e-10 * mesh.diagonal


@pytest.mark.parametrize("patches", ["region", "box"])
@pytest.mark.parametrize("seed", [0, 1])
def test_a_rotated_lattice_around_a_closed_mesh_is_one_exact_solid(tmp_path, patches, seed):
    mesh = ffd2step.load(SAMPLES / "bracket.obj")
    angles = np.random.default_rng(seed).uniform(-60, 60, 3)
    frame, _ = rotated_box(angles, points=mesh.vertices)
    convert_checked(tmp_path, mesh, oriented_lattice(mesh, frame, 0.05, seed), patches)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_sheared_lattice_is_exact_and_its_volume_is_the_lattices(tmp_path, seed):
    """A parallelepiped box (not orthonormal): the input area invariant scales the
    faces' local areas into world ones (box.area_factor)."""
    mesh = ffd2step.load(SAMPLES / "cube.stl")
    lattice = oriented_lattice(mesh, sheared_frame(seed), 0.04, seed, counts=(3, 4, 3))
    c, _ = convert_checked(tmp_path, mesh, lattice)
    exact = c.exact_area_volume()
    assert c.area_volume() == pytest.approx(exact, rel=1e-9)


def test_knot_planes_oblique_to_every_face_keep_their_degrees():
    """In a random rotation every face of a cube is oblique to every knot plane:
    region mode still makes one surface per face and slab, of the skew frame's
    bidegree, and the core is exact on its own samples."""
    from ffd2step.checks import sampling
    from ffd2step.core import pipeline

    mesh = ffd2step.load(SAMPLES / "cube.stl")
    frame, _ = rotated_box((17, 29, 41), points=mesh.vertices)
    lattice = oriented_lattice(mesh, frame, 0.03, 4)
    r = pipeline.run(mesh, lattice)
    normals = r.faces.groups.normal
    assert np.all(np.abs(normals) > 1e-3)  # no local axis parallel to a face
    smp = sampling.sample_mesh(r, 500, seed=2)
    assert sampling.patch_deviation(r, smp).max() <= 1e-10 * r.image_diagonal
    assert int(pg.sizes(r.cut.offsets).min()) >= 3


def test_the_command_line_rotates_a_lattice_and_converts_with_it(tmp_path):
    lat = tmp_path / "rotated.json"
    out = tmp_path / "cube.step"
    rep = tmp_path / "cube.json"
    r = run("lattice", str(SAMPLES / "cube.stl"), "-o", str(lat), "--rotate", "10,20,30", "--twist", "z:30")
    assert r.returncode == 0, r.stderr
    lattice = read_lattice(lat)
    assert not lattice.frame.is_identity
    r = run("convert", str(SAMPLES / "cube.stl"), "-o", str(out), "--lattice", str(lat), "--report", str(rep))
    assert r.returncode == 0, r.stderr
    assert json.loads(rep.read_text())["solids"] == 1
    r = run("verify", str(out), "--mesh", str(SAMPLES / "cube.stl"), "--lattice", str(lat))
    assert r.returncode == 0, r.stderr


def half_box_lattice(mesh, fixed_layers: int, seed: int = 0, move=0.03) -> Lattice:
    """A rotated 5x5x5 lattice over the lower half (in its own w) of the mesh, every
    control point moved at random but the ``fixed_layers`` layers at its top face,
    the one face the mesh crosses."""
    frame, b = rotated_box((10, -15, 20), points=mesh.vertices)
    b = b.copy()
    b[0] -= 1.0
    b[1, :2] += 1.0
    b[1, 2] = 0.5 * (b[0, 2] + b[1, 2])
    lat0 = identity_lattice(b, (2, 2, 2), (5, 5, 5), frame=frame)
    cp = lat0.control_points.copy()
    moved = np.zeros(cp.shape[:3], dtype=bool)
    moved[:, :, : 5 - fixed_layers] = True
    cp[moved] += np.random.default_rng(seed).uniform(-1, 1, (int(moved.sum()), 3)) * move * mesh.diagonal
    return Lattice(lat0.degree, lat0.knots, cp, frame=frame)


@pytest.mark.parametrize("patches", ["region", "box"])
@pytest.mark.parametrize("fixed_layers", [1, 2])
def test_a_lattice_over_part_of_a_model_is_one_exact_solid(tmp_path, patches, fixed_layers):
    """Exact against Lattice.deform on world points (the identity outside the box,
    PyGeM's rule), and the faces outside the box where they were."""
    mesh = ffd2step.load(SAMPLES / "bracket.obj")
    lattice = half_box_lattice(mesh, fixed_layers)
    local = lattice.frame.to_local(mesh.vertices)
    assert local[:, 2].max() > lattice.box[1, 2]  # the mesh reaches outside the box
    c, _ = convert_checked(tmp_path, mesh, lattice, patches)
    assert c.continuity == {"w+": fixed_layers - 1}
    assert c.statistics()["box_faces_crossed"] == {"w+": f"C^{fixed_layers - 1}"}
    outside = world_samples(mesh, 400, seed=3)
    outside = outside[lattice.frame.to_local(outside)[:, 2] > lattice.box[1, 2] + 1e-6]
    assert len(outside) > 50
    np.testing.assert_array_equal(lattice.deform(outside), outside)  # points outside stay
    shape = read_step(tmp_path / f"oriented-{patches}.step")
    assert FaceLocator(shape).distances(outside, pad=1e-6).max() <= 1e-10 * mesh.diagonal


def test_regions_outside_the_box_keep_one_planar_face():
    """Region mode: a planar region wholly outside the box (where the extended lattice
    is the identity) is one face, bidegree 1x1, uncut; one the box face crosses or
    inside it is not (docs/design.md, "Lattices over part of a model")."""
    from ffd2step.core import pipeline
    from ffd2step.core.local import lattice_over

    mesh = ffd2step.load(shared_mesh("fandisk"))
    user = half_box_lattice(mesh, 1)
    r = pipeline.run(mesh, lattice_over(mesh, user).lattice)
    top = user.box[1, 2]
    w = user.frame.to_local(mesh.vertices)[:, 2]
    region = r.polygon_region
    corner_w = w[mesh.indices]
    poly = np.repeat(np.arange(mesh.polygon_count), np.diff(mesh.offsets))
    lowest = np.full(region.max() + 1, np.inf)
    np.minimum.at(lowest, region[poly], corner_w)
    outside = lowest > top + 1e-9 * mesh.diagonal
    inside = np.full(region.max() + 1, -np.inf)
    np.maximum.at(inside, region[poly], corner_w)
    assert outside.sum() > 1000 and (inside < top).sum() > 1000
    groups = r.faces.groups
    face_region = groups.region[r.faces.face_group]
    per_region = np.bincount(face_region, minlength=len(outside))
    assert np.all(per_region[outside] == 1)  # one face each
    assert np.all(groups.bidegree[np.isin(groups.region, np.nonzero(outside)[0])] == 1)  # planar
    assert np.all(groups.bidegree[np.isin(groups.region, np.nonzero(inside < top)[0])] > 1)  # deformed


def test_a_region_reaching_past_a_thin_band_into_the_moved_box_is_not_kept_planar():
    """A mesh a hair (1e-6) past the top face of a box whose face layer alone is fixed:
    the added span is thinner than the band of its outer end, wider than the narrow
    band of the C^0 face. A triangle 1e-6 above the face is the identity's (planar);
    a vertical one reaching 1e-6 below the face into the moved box is not."""
    from ffd2step.core import pipeline
    from ffd2step.core.local import lattice_over

    h = 1e-6
    v = np.array(
        [
            [0.2, 0.2, 1 + h],
            [0.8, 0.2, 1 + h],
            [0.2, 0.8, 1 + h],
            [0.3, 0.5, 1 - h],
            [0.7, 0.5, 1 - h],
            [0.5, 0.5, 1 + h],
        ]
    )
    mesh = ffd2step.load(v, [[0, 1, 2], [3, 4, 5]])
    lat0 = identity_lattice(np.array([[0.0, 0, 0], [1, 1, 1]]), (2, 2, 2), (4, 4, 6))
    cp = lat0.control_points.copy()
    cp[:, :, :5] += np.random.default_rng(0).uniform(-1, 1, cp[:, :, :5].shape) * 0.03
    r = pipeline.run(mesh, lattice_over(mesh, Lattice(lat0.degree, lat0.knots, cp)).lattice)
    groups = r.faces.groups
    top, vertical = r.polygon_region[0], r.polygon_region[1]
    assert np.all(groups.bidegree[groups.region == top] == 1)
    assert np.all(groups.bidegree[groups.region == vertical] > 1)


@pytest.mark.parametrize("hair", [1e-9, 5e-8, 1.5e-7, 3e-7, 1e-6, 5e-6])
def test_a_mesh_a_hair_past_a_box_face_is_one_exact_solid(tmp_path, hair):
    """The top of the bracket a hair (1e-9 to 5e-6 model units) above the box's top
    face, whose layer alone is fixed (C^0 there): the added span is that thin and the
    face a C^0 knot plane with a gradient jump; still exact and closed (3e-7 failed
    while the C^0 band's floor was 3 confusions)."""
    mesh = ffd2step.load(SAMPLES / "bracket.obj")
    b = mesh.bounds.copy()
    b[1, 2] -= hair
    lat0 = identity_lattice(b, (2, 2, 2), (5, 5, 5))
    cp = lat0.control_points.copy()
    cp[:, :, :4] += np.random.default_rng(0).uniform(-1, 1, cp[:, :, :4].shape) * 0.03 * mesh.diagonal
    c, _ = convert_checked(tmp_path, mesh, Lattice(lat0.degree, lat0.knots, cp))
    assert c.continuity == {"w+": 0}  # the face names are the lattice's own axes u, v, w


@pytest.mark.parametrize("fixed_layers", [1, 2])
def test_continuity_across_the_box_face_is_measured(fixed_layers):
    """C^0 with the outer layer fixed (values agree, first derivatives do not), C^1
    with two (first derivatives agree too), measured on the face from both sides."""
    from ffd2step.core.local import lattice_over

    mesh = ffd2step.load(SAMPLES / "bracket.obj")
    user = half_box_lattice(mesh, fixed_layers)
    ext = lattice_over(mesh, user).lattice
    top = user.box[1, 2]
    rng = np.random.default_rng(5)
    face = np.column_stack([rng.uniform(*user.box[:, 0], 50), rng.uniform(*user.box[:, 1], 50), np.full(50, top)])
    eps = 1e-6 * (user.box[1, 2] - user.box[0, 2])
    inside = ext.find_spans(face - [0, 0, eps])
    outside = ext.find_spans(face + [0, 0, eps])
    assert np.all(inside[:, 2] != outside[:, 2])
    value_jump = np.abs(ext.evaluate(face, inside) - ext.evaluate(face, outside)).max()
    slope_jump = np.abs(ext.jacobian(face, inside) - ext.jacobian(face, outside)).max()
    assert value_jump <= 1e-12 * mesh.diagonal
    if fixed_layers == 1:
        assert slope_jump > 1e-3
    else:
        assert slope_jump <= 1e-12


def test_a_moved_control_point_on_a_crossed_box_face_is_refused(tmp_path):
    mesh = ffd2step.load(SAMPLES / "bracket.obj")
    lattice = half_box_lattice(mesh, 1)
    cp = lattice.control_points.copy()
    cp[2, 2, 4] += 1.0
    lat = tmp_path / "tear.json"
    from ffd2step.io.lattice_json import write_lattice

    write_lattice(Lattice(lattice.degree, lattice.knots, cp, frame=lattice.frame), lat)
    out = tmp_path / "tear.step"
    r = run("convert", str(SAMPLES / "bracket.obj"), "-o", str(out), "--lattice", str(lat))
    assert r.returncode == 2, r.stderr
    assert "box face w+" in r.stderr and "[2][2][4]" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_the_control_net_is_written_as_a_step_wireframe(tmp_path):
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_VERTEX
    from OCP.TopoDS import TopoDS

    from ffd2step.occ_impl.inspection import subshapes

    lat, net = tmp_path / "l.json", tmp_path / "net.step"
    r = run(
        "lattice",
        SAMPLES / "cube.stl",
        "-o",
        lat,
        "--points",
        "3",
        "4",
        "5",
        "--rotate",
        "0,0,20",
        "--twist",
        "z:30",
        "--control-net",
        net,
    )
    assert r.returncode == 0, r.stderr
    lattice = read_lattice(lat)
    shape = read_step(net)
    assert len(subshapes(shape, TopAbs_EDGE)) == 2 * 4 * 5 + 3 * 3 * 5 + 3 * 4 * 4
    pts = np.array([BRep_Tool.Pnt_s(TopoDS.Vertex_s(v)).Coord() for v in subshapes(shape, TopAbs_VERTEX)])
    cp = lattice.control_points.reshape(-1, 3)
    nearest = np.linalg.norm(pts[:, None, :] - cp[None, :, :], axis=2).min(axis=1)
    assert nearest.max() <= 1e-12 and len(np.unique(np.round(pts, 9), axis=0)) == len(cp)
    # an existing file is not overwritten by a failing run
    r = run("lattice", SAMPLES / "cube.stl", "-o", lat, "--control-net", lat)
    assert r.returncode == 2 and read_lattice(lat).counts == (3, 4, 5)


def test_a_left_handed_frame_is_no_fold(tmp_path):
    """A reflected box (axes of determinant -1): the lattice's identity is the
    identity, not a fold, and the conversion gives the input back."""
    mesh = ffd2step.load(SAMPLES / "cube.stl")
    frame = Frame(origin=np.zeros(3), axes=np.diag([1.0, 1.0, -1.0]))
    local = frame.to_local(mesh.vertices)
    lattice = identity_lattice(np.array([local.min(axis=0), local.max(axis=0)]), (2, 2, 2), (3, 3, 3), frame=frame)
    c, _ = convert_checked(tmp_path, mesh, lattice)
    assert not c.folded and c.fold_min_jacobian == pytest.approx(1.0)
    assert c.area_volume() == pytest.approx((6.0, 1.0), rel=1e-12)
