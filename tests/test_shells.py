"""Shells, voids and touching bodies; closed meshes stay closed through cleaning
(docs/design.md, "Shells, voids and touching bodies")."""

import numpy as np
import pytest
import trimesh
from conftest import ROOT, freecad_read, missing, run

import ffd2step
from ffd2step import tolerances as tol
from ffd2step.app.conversion import topology_notes
from ffd2step.app.lattice_setup import make_lattice
from ffd2step.geometry import polygons as pg
from ffd2step.geometry.lattice import identity_lattice
from ffd2step.settings import Settings

PARTS = ROOT.parent / "shared" / "parts" / "voron-0"


def voron_part(name: str):
    path = PARTS / name
    if not path.exists():
        missing(f"{path} is absent (the Voron 0 parts live in ../shared/parts/voron-0)")
    return path


def box(lo, hi, inward=False) -> np.ndarray:
    """(12, 3, 3) float: the triangles of an axis-aligned box, outward (or inward)."""
    m = trimesh.creation.box(bounds=np.array([lo, hi], dtype=float))
    tri = m.vertices[m.faces]
    return tri[:, ::-1] if inward else tri


def soup(*parts) -> tuple[np.ndarray, np.ndarray]:
    """Triangle soups -> (vertices, faces) as an STL holds them (cleaning merges)."""
    tri = np.concatenate(parts)
    return tri.reshape(-1, 3), np.arange(3 * len(tri)).reshape(-1, 3)


def signed_volume(vertices, triangles) -> float:
    """About the triangles' own centre, so that a part far from the origin keeps its digits."""
    p = vertices[triangles]
    p = p - p.reshape(-1, 3).mean(axis=0)
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def moved(tri: np.ndarray, rng) -> np.ndarray:
    """A random rotation and translation of a triangle soup."""
    rot = trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3]
    return tri @ rot.T + rng.uniform(-500, 500, size=3)


def convert_and_check(tmp_path, mesh, name, lattice=None):
    c = ffd2step.convert(mesh, lattice)
    rep = c.write_step(tmp_path / f"{name}.step")
    assert rep.passed and rep.valid, rep.failures
    return c, rep


# --- 1. internal voids ---------------------------------------------------------------


def test_hollow_box_is_one_solid_with_a_void(tmp_path):
    """build123d's hollow box (one solid, two shells, volume 7000), exported as STL:
    one solid with one void (it was two overlapping solids of volume 9000)."""
    import build123d as bd

    path = tmp_path / "hollow.stl"
    bd.export_stl(bd.Box(20, 20, 20) - bd.Box(10, 10, 10), str(path))
    mesh = ffd2step.load(path)
    assert mesh.closed.tolist() == [True, True] and mesh.solid_count == 1 and mesh.void_count == 1
    assert not mesh.overlap.any() and mesh.report.flipped_components == 0 and mesh.report.notes == []
    exact = signed_volume(mesh.vertices, mesh.triangles())
    assert exact == pytest.approx(7000.0, rel=1e-12)
    c, rep = convert_and_check(tmp_path, mesh, "hollow")
    assert (rep.solids, rep.shells, rep.free_edges) == (1, 2, 0)
    assert rep.volume == pytest.approx(exact, rel=1e-9)
    st = c.statistics()
    assert (st["solids"], st["shells"], st["voids"]) == (1, 2, 1)
    text = (tmp_path / "hollow.step").read_text()
    assert "BREP_WITH_VOIDS" in text and "ORIENTED_CLOSED_SHELL" in text
    # build123d and FreeCAD read one solid with two shells back
    back = bd.import_step(str(tmp_path / "hollow.step"))
    assert len(back.solids()) == 1 and len(back.solids()[0].shells()) == 2
    assert back.volume == pytest.approx(7000.0, rel=1e-9)
    got = freecad_read(tmp_path / "hollow.step", timeout=600)
    assert (got["solids"], got["shells"], got["valid"], got["check"]) == (1, 2, True, "ok")
    assert got["volume"] == pytest.approx(7000.0, rel=1e-9)


def test_hollow_box_under_a_lattice_is_exact(tmp_path):
    """The void is subtracted in the deformed solid too: the file's volume is the exact
    volume integrated from the lattice (measure.py, a route of its own)."""
    from conftest import random_lattice

    mesh = ffd2step.load(*soup(box((0, 0, 0), (20, 20, 20)), box((5, 5, 5), (15, 15, 15), inward=True)))
    c, rep = convert_and_check(tmp_path, mesh, "bent", random_lattice(mesh, amplitude=0.04, seed=3, twist_deg=25))
    assert (rep.solids, rep.shells) == (1, 2)
    assert rep.volume == pytest.approx(c.exact_area_volume()[1], rel=1e-9)


def test_two_voids_in_one_part(tmp_path):
    import build123d as bd

    path = tmp_path / "two.stl"
    part = bd.Box(30, 20, 20) - bd.Pos(-7, 0, 0) * bd.Box(5, 5, 5) - bd.Pos(7, 0, 0) * bd.Box(5, 5, 5)
    bd.export_stl(part, str(path))
    mesh = ffd2step.load(path)
    assert mesh.solid_count == 1 and mesh.void_count == 2
    _, rep = convert_and_check(tmp_path, mesh, "two")
    assert (rep.solids, rep.shells) == (1, 3)
    assert rep.volume == pytest.approx(30 * 20 * 20 - 2 * 125, rel=1e-9)


def nested() -> list[np.ndarray]:
    """A solid with a void, an island solid in the void."""
    return [box((0, 0, 0), (20, 20, 20)), box((4, 4, 4), (16, 16, 16), inward=True), box((8, 8, 8), (12, 12, 12))]


def test_solid_inside_a_void_inside_a_solid(tmp_path):
    mesh = ffd2step.load(*soup(*nested()))
    assert mesh.solid_count == 2 and mesh.void_count == 1
    assert mesh.solid.tolist() == [0, 0, 1] and mesh.void.tolist() == [False, True, False]
    _, rep = convert_and_check(tmp_path, mesh, "island")
    assert (rep.solids, rep.shells) == (2, 3)
    assert rep.volume == pytest.approx(8000 - 1728 + 64, rel=1e-9)


@pytest.mark.parametrize("seed", range(12))
def test_nesting_is_invariant_under_rigid_motion(seed):
    """Random rotations and translations (far from the origin) and shell order of the
    nested configuration: the same solids and voids, the volume the mesh's own."""
    rng = np.random.default_rng(seed)
    parts = nested()
    order = rng.permutation(3)
    tri = moved(np.concatenate([parts[k] for k in order]), rng)
    mesh = ffd2step.load(*soup(tri))
    assert mesh.solid_count == 2 and mesh.void_count == 1 and not mesh.overlap.any()
    void = mesh.component[np.nonzero(np.isin(mesh.source // 12, np.nonzero(order == 1)[0]))[0]]
    assert np.unique(void).size == 1 and mesh.void[void[0]]
    assert mesh.report.notes == [] and mesh.report.flipped_components == 0
    assert signed_volume(mesh.vertices, mesh.triangles()) == pytest.approx(8000 - 1728 + 64, rel=1e-9)


def test_inward_shells_nothing_encloses_are_turned_outward():
    """The outer shell written inward (the void right): the outer one is turned, with
    the note it always had; the whole mesh inside out is turned as a whole."""
    outer_in = ffd2step.load(*soup(box((0, 0, 0), (20, 20, 20), inward=True), box((5, 5, 5), (15, 15, 15), True)))
    assert outer_in.solid_count == 1 and outer_in.void_count == 1 and outer_in.report.flipped_components == 1
    assert outer_in.report.notes == ["1 inward-facing closed components turned outward"]
    assert signed_volume(outer_in.vertices, outer_in.triangles()) == pytest.approx(7000, rel=1e-12)
    reversed_all = ffd2step.load(*soup(*(t[:, ::-1] for t in nested())))
    assert reversed_all.solid_count == 2 and reversed_all.void_count == 1 and not reversed_all.overlap.any()
    assert len(reversed_all.report.notes) == 1 and "inside out" in reversed_all.report.notes[0]
    assert signed_volume(reversed_all.vertices, reversed_all.triangles()) == pytest.approx(6336, rel=1e-12)


@pytest.mark.parametrize(
    "parts, says, voids",
    [
        ([box((0, 0, 0), (2, 2, 2)), box((0.5, 0.5, -1), (1.5, 1.5, 3))], "crosses the surface of component", 0),
        ([box((0, 0, 0), (4, 4, 4)), box((1, 1, 1), (2, 2, 2))], "lies inside the material of component 0", 0),
        (
            [box((0, 0, 0), (9, 9, 9)), box((1, 1, 1), (8, 8, 8), True), box((3, 3, 3), (4, 4, 4), True)],
            "faces inward inside the void of component 1",
            1,
        ),
    ],
    ids=["crossing", "inside-material", "inward-in-void"],
)
def test_overlapping_bodies_are_said_and_fail_require_solid(tmp_path, parts, says, voids):
    """Before: every inward closed component turned outward, each a solid, nothing said."""
    mesh = ffd2step.load(*soup(*parts))
    assert mesh.overlap.any() and mesh.closed.all()
    assert any("bodies overlap" in n and says in n for n in mesh.report.notes), mesh.report.notes
    # the overlapping body a solid of its own (turned outward), a void left its solid's
    assert mesh.solid_count == len(parts) - voids and mesh.void_count == voids
    assert signed_volume(mesh.vertices, mesh.triangles()) > 0
    v, f = soup(*parts)
    path = tmp_path / "overlap.stl"
    trimesh.Trimesh(v, f, process=False).export(path)
    r = run("convert", path, "-o", tmp_path / "o.step", "--require-solid")
    assert r.returncode == 1, r.stderr
    assert "bodies overlap" in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert "--require-solid" in last and "overlap" in last and "o.invalid.step" in last


def outward(tri: np.ndarray, centre) -> np.ndarray:
    """Triangles of a convex polygon set wound so that their normals point away from centre."""
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    away = np.einsum("ij,ij->i", n, tri.mean(axis=1) - np.asarray(centre, float)) > 0
    return np.where(away[:, None, None], tri, tri[:, ::-1])


def void_touching_the_outside() -> list[np.ndarray]:
    """A box [0, 4]^3 with a void, a prism of diamond section (x, y) (2, 4), (3, 3),
    (2, 2), (1, 3) over z in [1, 3], whose top edge lies in the box's face y = 4: the
    void meets the outside along that edge (four polygons on it), as in the Voron part
    FS_Hotend_Mount_Drop_Effect_XG."""
    outer = [t for t in box((0, 0, 0), (4, 4, 4)) if not np.all(t[:, 1] == 4)]
    xz = {"a": (0, 0), "b": (4, 0), "c": (4, 4), "d": (0, 4), "p": (2, 1), "q": (2, 3)}
    top = [[xz[k] for k in t] for t in ("abp", "bcq", "bqp", "cdq", "dap", "dpq")]
    top = np.array([[[x, 4.0, z] for x, z in t] for t in top])
    outer = outward(np.concatenate([np.array(outer), top]), (2, 2, 2))
    ring = np.array([[2, 4], [3, 3], [2, 2], [1, 3]], float)
    lo, hi = np.c_[ring, np.full(4, 1.0)], np.c_[ring, np.full(4, 3.0)]
    sides = [t for k in range(4) for t in ([lo[k], lo[(k + 1) % 4], hi[(k + 1) % 4]], [lo[k], hi[(k + 1) % 4], hi[k]])]
    caps = [[lo[0], lo[1], lo[2]], [lo[0], lo[2], lo[3]], [hi[0], hi[1], hi[2]], [hi[0], hi[2], hi[3]]]
    void = outward(np.array(sides + caps), (2, 3, 2))[:, ::-1]
    return [outer, void]


def test_void_touching_the_outside_along_an_edge(tmp_path):
    """Paired by material wedges the two shells would be one shell pinched along the
    edge, which Open CASCADE reads back as two: each region of the outside (the outer
    one, the void) bounds a shell of its own. Before: two solids, the void turned
    outward (volume 68)."""
    mesh = ffd2step.load(*soup(*void_touching_the_outside()))
    assert mesh.closed.tolist() == [True, True] and mesh.solid_count == 1 and mesh.void_count == 1
    assert mesh.report.touching_edges == 1 and not mesh.overlap.any()
    assert signed_volume(mesh.vertices, mesh.triangles()) == pytest.approx(64 - 4, rel=1e-12)
    _, rep = convert_and_check(tmp_path, mesh, "pinched")
    assert (rep.solids, rep.shells, rep.free_edges) == (1, 2, 0)
    assert rep.volume == pytest.approx(60, rel=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_winding_tree_agrees_with_the_full_sum(seed):
    """The tree's expansions keep every winding number within a few hundredths of the
    sum over all triangles, on random points in the box and a hair off the surface, and
    find the same points on the surface."""
    from ffd2step.mesh.shells import WindingTree, winding_numbers

    rng = np.random.default_rng(seed)
    m = trimesh.creation.icosphere(subdivisions=4, radius=rng.uniform(1, 50))
    m.apply_translation(rng.uniform(-400, 400, size=3))
    tri = m.vertices[m.faces]
    lo, hi = m.bounds
    on = m.triangles_center[rng.choice(len(m.faces), 20)]
    off = m.triangles_center[rng.choice(len(m.faces), 40)] + rng.normal(scale=1e-4 * m.scale, size=(40, 3))
    pts = np.concatenate([lo + rng.random((120, 3)) * (hi - lo), on, off])
    slack = tol.coincident_distance(float(np.abs(tri).max()))
    exact, touch = winding_numbers(pts, tri, slack)
    fast, fast_touch = WindingTree(tri)(pts, slack)
    assert np.abs(fast - exact).max() < 0.05
    assert np.array_equal(touch, fast_touch) and touch[120:140].all()
    clear = ~touch
    assert np.array_equal(np.rint(fast[clear]), np.rint(exact[clear]))
    assert np.all(np.abs(exact[clear] - np.rint(exact[clear])) < 1e-6)


# --- 2. bodies touching along a shared face ------------------------------------------


def touching_boxes(shared_twins: bool) -> np.ndarray:
    """Two unit boxes sharing the face x = 1, each closed with its own copy of it:
    the exact reverse of the other's (``shared_twins``), or the other diagonal."""
    a = box((0, 0, 0), (1, 1, 1))
    b = box((1, 0, 0), (2, 1, 1))
    on_a = np.all(a[:, :, 0] == 1, axis=1)
    on_b = np.all(b[:, :, 0] == 1, axis=1)
    if shared_twins:
        face = a[on_a][:, ::-1]
    else:  # the square split along the diagonal that a's copy does not use
        sq = np.array([[1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 0, 1]], float)
        used = {tuple(sorted(map(tuple, t))) for t in a[on_a]}
        one = [sq[[0, 2, 1]], sq[[0, 3, 2]]]  # outward -x: clockwise seen from +x
        two = [sq[[0, 3, 1]], sq[[1, 3, 2]]]
        face = np.array(two if any(tuple(sorted(map(tuple, t))) in used for t in one) else one)
    return np.concatenate([a, b[~on_b], face])


@pytest.mark.parametrize("shared_twins", [True, False], ids=["reversed-copies", "other-diagonal"])
def test_touching_boxes_are_two_solids(tmp_path, shared_twins):
    """Before: the opposite copies were dropped as duplicates (both boxes open), or the
    shared face's edges of four polygons cut each box into pieces."""
    mesh = ffd2step.load(*soup(touching_boxes(shared_twins)))
    assert mesh.closed.tolist() == [True, True] and mesh.solid_count == 2 and not mesh.overlap.any()
    assert mesh.report.dropped_duplicate == 0 and mesh.report.touching_edges >= 4
    assert mesh.report.unpaired_edges == 0
    notes = sum(topology_notes(mesh), [])
    assert not any("non-manifold" in n for n in notes) and not any("open" in n for n in notes)
    _, rep = convert_and_check(tmp_path, mesh, "touching")
    assert (rep.solids, rep.shells, rep.free_edges) == (2, 2, 0)
    assert rep.volume == pytest.approx(2.0, rel=1e-12)


@pytest.mark.parametrize("seed", range(12))
def test_touching_boxes_under_rigid_motion(seed):
    rng = np.random.default_rng(100 + seed)
    tri = moved(touching_boxes(bool(seed % 2)), rng)
    mesh = ffd2step.load(*soup(tri[rng.permutation(len(tri))]))
    assert mesh.closed.tolist() == [True, True] and mesh.solid_count == 2 and not mesh.overlap.any()
    for c in range(2):
        body = mesh.triangles()[mesh.component[pg.fan_triangles(mesh.indices, mesh.offsets)[1]] == c]
        assert signed_volume(mesh.vertices, body) == pytest.approx(1.0, rel=1e-9)


def test_multibody_part_every_body_a_closed_solid():
    """The Voron faceplate with its coloured inserts (bodies touching along shared
    faces): each body closed, its volume trimesh's of its own triangles; before, 1,425
    shells and no solid."""
    mesh = ffd2step.load(voron_part("Multibody_STLs_Display_Display_Faceplate_Multibody_x1.stl"))
    assert mesh.closed.all() and mesh.solid_count == mesh.closed.size == 14 and mesh.void_count == 0
    assert not mesh.overlap.any() and mesh.report.unpaired_edges == 0 and mesh.report.touching_edges == 2641
    tri_comp = mesh.component[pg.fan_triangles(mesh.indices, mesh.offsets)[1]]
    for c in range(mesh.closed.size):
        body = trimesh.Trimesh(mesh.vertices, mesh.triangles()[tri_comp == c], process=True)
        assert body.is_watertight and body.volume > 0
        assert signed_volume(mesh.vertices, mesh.triangles()[tri_comp == c]) == pytest.approx(body.volume, rel=1e-12)
    whole = trimesh.load(voron_part("Multibody_STLs_Display_Display_Faceplate_Multibody_x1.stl"), force="mesh")
    assert signed_volume(mesh.vertices, mesh.triangles()) == pytest.approx(whole.volume, rel=1e-12)


@pytest.mark.slow
def test_multibody_part_converts_to_its_solids(tmp_path):
    """7,181 faces: about 40 s, mostly reading the file back and checking it."""
    mesh = ffd2step.load(voron_part("Multibody_STLs_Display_Display_Faceplate_Multibody_x1.stl"))
    lat = identity_lattice(mesh.bounds, (2, 2, 2), (4, 4, 4))
    _, rep = convert_and_check(tmp_path, mesh, "multibody", lat)
    assert (rep.solids, rep.shells, rep.free_edges) == (14, 14, 0)
    assert rep.volume == pytest.approx(signed_volume(mesh.vertices, mesh.triangles()), rel=1e-9)


# --- 3. closed stays closed ----------------------------------------------------------


def planar_box(rng, caps: int, needles: int, junctions: int):
    """A box with its faces subdivided (planar regions of several triangles), then at
    random interior edges a -> b of those faces, with m a point of the edge:
    a zero-area cap (a, m, b) and the triangle across split at m (watertight, with a
    triangle of three collinear corners); a needle, the same with m a hair off the
    edge; or a T-junction, the triangle across split at m and nothing else."""
    m = trimesh.creation.box(extents=(3.0, 2.0, 1.5)).subdivide().subdivide()
    v = m.vertices + np.array([400.0, -300.0, 250.0])  # far from the origin, as CAD exports are
    faces = [list(f) for f in m.faces]
    verts = [p for p in v]
    normals = m.face_normals
    # interior edges of planar faces: the two triangles on them have one normal
    edges = {}
    for t, f in enumerate(faces):
        for k in range(3):
            edges.setdefault((f[k], f[(k + 1) % 3]), t)
    candidates = [(a, b) for (a, b), t in edges.items() if a < b and np.allclose(normals[t], normals[edges[(b, a)]])]
    picks = rng.choice(len(candidates), size=caps + needles + junctions, replace=False)
    kinds = ["cap"] * caps + ["needle"] * needles + ["junction"] * junctions
    diag = float(np.linalg.norm(np.ptp(v, axis=0)))
    made = {"cap": 0, "needle": 0, "junction": 0}
    for kind, i in zip(kinds, picks.tolist()):
        a, b = candidates[i]
        t1, t2 = edges.get((a, b)), edges.get((b, a))
        f2 = faces[t2]
        if (b, a) not in [(f2[k], f2[(k + 1) % 3]) for k in range(3)]:
            continue  # an edge already split by an earlier pick
        p = verts[a] + rng.uniform(0.2, 0.8) * (verts[b] - verts[a])
        if kind == "needle":  # off the edge in the face's plane: a fifth of the area cleaning keeps
            side = np.cross(normals[t1], verts[b] - verts[a])
            p = p + 0.4 * tol.AREA_REL * diag**2 * side / np.linalg.norm(side) ** 2
        verts.append(p)
        mid = len(verts) - 1
        y = next(x for x in f2 if x not in (a, b))
        faces[t2] = [b, mid, y]
        faces.append([mid, a, y])
        if kind != "junction":
            faces.append([a, mid, b])
        made[kind] += 1
        for e in ((a, b), (b, a)):
            edges.pop(e, None)
    return np.array(verts), np.array(faces), float(np.prod([3.0, 2.0, 1.5])), made


@pytest.mark.parametrize("seed", range(10))
def test_caps_needles_and_t_junctions_keep_a_closed_mesh_closed(seed):
    """Before: cleaning dropped the zero-area triangles and left their holes open (and
    the T-junctions were open from the start)."""
    rng = np.random.default_rng(seed)
    v, f, volume, made = planar_box(rng, *(int(x) for x in rng.integers(1, 4, size=3)))
    assert made["cap"] and made["needle"] and made["junction"]
    mesh = ffd2step.load(v, f)
    r = mesh.report
    assert mesh.closed.tolist() == [True] and mesh.solid_count == 1, r.notes
    assert r.dropped_degenerate == made["cap"] + made["needle"]
    assert r.split_at_t_junctions == sum(made.values())
    assert sum(topology_notes(mesh), []) == []
    tri = mesh.triangles()
    assert trimesh.Trimesh(mesh.vertices, tri, process=False).is_watertight
    area = 0.5 * np.linalg.norm(pg.newell_normals(mesh.vertices, mesh.indices, mesh.offsets), axis=1)
    assert area.min() > tol.AREA_REL * mesh.diagonal**2  # no zero-area polygon left or made
    assert signed_volume(mesh.vertices, tri) == pytest.approx(volume, rel=1e-9)


def test_closed_with_caps_converts_to_one_exact_solid(tmp_path):
    from conftest import random_lattice

    v, f, volume, _ = planar_box(np.random.default_rng(7), 2, 2, 2)
    mesh = ffd2step.load(v, f)
    _, rep = convert_and_check(tmp_path, mesh, "caps")
    assert (rep.solids, rep.shells, rep.free_edges) == (1, 1, 0)
    assert rep.volume == pytest.approx(volume, rel=1e-9)
    c, rep = convert_and_check(tmp_path, mesh, "caps-bent", random_lattice(mesh, amplitude=0.03, seed=2))
    assert rep.solids == 1 and rep.volume == pytest.approx(c.exact_area_volume()[1], rel=1e-9)


def test_voron_tensioner_is_closed():
    """Watertight (trimesh) with a triangle of three distinct collinear corners: was
    'component 0 is open: 3 boundary edges'."""
    path = voron_part("B_Drive_Tensioner_x1.stl")
    mesh = ffd2step.load(path)
    assert mesh.closed.tolist() == [True] and mesh.solid_count == 1
    assert mesh.report.dropped_degenerate == 1 and mesh.report.split_at_t_junctions == 1
    whole = trimesh.load(path, force="mesh")
    assert whole.is_watertight
    assert signed_volume(mesh.vertices, mesh.triangles()) == pytest.approx(whole.volume, rel=1e-12)


def test_zero_thickness_fin_is_dropped():
    """A face folded onto its reverse on a body's edge (the fin of no thickness
    Z_Motor_Mount has): both go, the body is closed."""
    cube = box((0, 0, 0), (1, 1, 1))
    a, b, tip = np.array([1.0, 0, 0]), np.array([1.0, 1, 0]), np.array([2.0, 0.5, 0])
    fin = np.array([[a, b, tip], [b, a, tip]])
    mesh = ffd2step.load(*soup(cube, fin))
    assert mesh.closed.tolist() == [True] and mesh.report.dropped_folded == 2
    real = ffd2step.load(voron_part("Z_Motor_Mount_x1.stl"))
    assert real.closed.tolist() == [True] and real.report.dropped_folded == 2
    # a surface written twice, once reversed, and nothing else keeps one side
    sheet = box((0, 0, 0), (1, 1, 1))[:2]
    two = ffd2step.load(*soup(sheet, sheet[:, ::-1]))
    assert two.polygon_count == 2 and two.closed.tolist() == [False] and two.report.dropped_duplicate == 2


def test_open_mesh_keeps_its_note():
    """A box without its top: nothing to close, the note as before."""
    cube = box((0, 0, 0), (1, 1, 1))
    top = np.all(cube[:, :, 2] == 1, axis=1)
    mesh = ffd2step.load(*soup(cube[~top]))
    assert mesh.closed.tolist() == [False] and mesh.solid_count == 0 and mesh.report.split_at_t_junctions == 0
    assert topology_notes(mesh) == (["component 0 is open: 4 boundary edges, it becomes a shell, not a solid"], [])
    # a corner of another part on its open edge is not a T-junction: nothing runs along
    # the edge from it (splitting the box's triangle there would close nothing)
    fin = np.array([[[0.5, 0.0, 1.0], [0.4, 0.0, 2.0], [0.6, 0.0, 2.0]]])
    touching = ffd2step.load(*soup(cube[~top], fin))
    assert touching.report.split_at_t_junctions == 0 and touching.polygon_count == 11
    assert touching.closed.tolist() == [False, False]


@pytest.mark.slow
def test_a_real_part_under_twist_and_bend_verifies(tmp_path):
    """The faceplate's polygons of one face have float32 corners whose normals differ by
    a few 1e-6: before, faces of that face went to the wrong one of its planes and the
    twisted and bent part failed the area invariant (4 planes "not covered once")."""
    mesh = ffd2step.load(voron_part("Display_Display_Faceplate_x1.stl"))
    lattice = make_lattice(mesh, Settings(deformations=(("twist", "z:30"), ("bend", "x:20"))))
    rep = ffd2step.convert(mesh, lattice).write_step(tmp_path / "faceplate.step", samples=2000)
    assert rep.passed and rep.solids == 1 and rep.input_area_rel_error < 1e-9


def _sliver(lo, hi):
    """(4, 3, 3) float: a closed tetrahedron of four nearly collinear corners from lo to
    hi (1e-9 off the line), outward: the shape of a CAD export's zero-volume sliver."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    q = lo + np.array([0.0, 1 / 3, 2 / 3, 1.0])[:, None] * (hi - lo)
    q += np.array([[0, 0, 0], [0, 0, 1e-9], [0, 1e-9, 0], [0, 0, -1e-9]])
    tri = q[np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    return tri if np.einsum("ij,ij->i", a, np.cross(b, c)).sum() > 0 else tri[:, ::-1]


def test_a_closed_sliver_of_no_volume_beside_a_body_is_no_void(tmp_path):
    """A closed sliver of four nearly collinear corners (a CAD export's) encloses
    nothing: it is dropped with a note, not made a void shell, and the file verifies,
    the input area invariant applying the same rule to the polygons as read."""
    cube = box((0, 0, 0), (1, 1, 1))
    mesh = ffd2step.load(*soup(cube, _sliver((0.3, 0.5, 0.5), (0.6, 0.5, 0.5))))
    assert mesh.solid_count == 1 and mesh.void_count == 0 and mesh.report.dropped_folded == 4
    assert any("thinner than" in n for n in mesh.report.notes), mesh.report.notes
    lattice = make_lattice(mesh, Settings(deformations=(("twist", "z:30"),)))
    rep = ffd2step.convert(mesh, lattice).write_step(tmp_path / "sliver.step", samples=500)
    assert rep.passed and rep.solids == 1 and rep.input_area_rel_error < 1e-9, rep.failures
    # a thin void that is a void (0.01 thick) stays
    thin = box((0.2, 0.2, 0.5), (0.8, 0.8, 0.51), inward=True)
    kept = ffd2step.load(*soup(cube, thin))
    assert kept.solid_count == 1 and kept.void_count == 1 and kept.report.dropped_folded == 0
    # alone, thin bodies are kept (a hull of nearly planar faces is all there is)
    alone = ffd2step.load(*soup(_sliver((0, 0, 0), (1, 0, 0)), _sliver((0, 2, 0), (1, 2, 0))))
    assert alone.report.dropped_folded == 0


def test_the_area_check_finds_slivers_by_itself():
    """The input area invariant's own rule (components of its own, from the polygons as
    read): a sliver's polygons are in no plane beside a body, in planes alone."""
    from ffd2step.checks.input_planes import input_planes

    cube = box((0, 0, 0), (1, 1, 1))
    for parts, in_plane in (
        ((cube, _sliver((0.3, 0.5, 0.5), (0.6, 0.5, 0.5))), False),
        ((_sliver((0, 0, 0), (1, 0, 0)),), True),
    ):
        v, f = soup(*parts)
        offsets = np.arange(0, 3 * len(f) + 1, 3)
        planes = input_planes(v, f.ravel(), offsets, np.ones(len(f), dtype=bool))
        assert np.all((planes.cluster[-4:] >= 0) == in_plane), planes.cluster[-4:]
        if not in_plane:
            assert np.all(planes.cluster[:12] >= 0)


@pytest.mark.slow
def test_the_fan_saver_mount_is_one_solid_without_a_void(tmp_path):
    """The real part: its 4-triangle sliver (3e-10 mm3, touching the outer skin along
    an edge) goes; one solid, no void, verified under a twist."""
    path = voron_part("Toolheads_Hotend_Mounts_Fan_Saver_FS_Hotend_Mount_Drop_Effect_XG.stl")
    mesh = ffd2step.load(path)
    assert mesh.solid_count == 1 and mesh.void_count == 0 and mesh.report.dropped_folded == 4
    lattice = make_lattice(mesh, Settings(deformations=(("twist", "z:30"), ("bend", "x:20"))))
    rep = ffd2step.convert(mesh, lattice).write_step(tmp_path / "fs.step", samples=2000)
    assert rep.passed and rep.solids == 1 and rep.input_area_rel_error < 1e-9, rep.failures
