"""Headless figures (PNG) for the README and docs, recomputed from the library.

``docs/exact-vs-vertex.png``: the 12-triangle cube in a 4x4x4 degree-2 lattice,
twisted by 60 degrees: traditional FFD moves the 8 vertices and keeps 12 flat
triangles; ffd2step's exact image is curved.

``docs/panels.png``: the paper's Sect. 4.1 panels on samples/bracket.obj in a
degree-2, 5x5x5 lattice, twisted 40 degrees about z and bent 30 degrees about x:
(a) the mesh with the lattice, (b) vertex-only FFD, (c) uniform subdivision (2
levels, then vertex FFD), (d) the cut pieces coloured by coplanar group (the
paper's per-box groups), (e) the untrimmed surfaces, (f) the final trimmed faces
(region mode, the default). Exact images are drawn from the lattice evaluated on a
fine subdivision of the cut pieces, which is what the STEP faces are (to 1e-13).

``docs/cad-part.png``: a CAD part before and after (``Hotend_Mount_Dragon.step`` of
the shared Voron 0 set, skipped where absent): the part as read and its control net,
then ``ffd2step convert``'s result under the CAD default lattice (degree 2, 3x3x3
control points, a Bézier lattice over the part's box) twisted 30 degrees about z and
bent 20 about x, as the benchmarks' CAD section measures it. Both are drawn from Open
CASCADE's triangulation of their faces, coloured by the input face's surface type.

Run: python scripts/figures.py [exact-vs-vertex|panels|cad-part ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import trimesh  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection  # noqa: E402

from ffd2step import load  # noqa: E402
from ffd2step.app.edits import bend, twist  # noqa: E402
from ffd2step.core import pipeline  # noqa: E402
from ffd2step.core.baselines import subdivide  # noqa: E402
from ffd2step.geometry import polygons as pg  # noqa: E402
from ffd2step.geometry.lattice import Lattice, identity_lattice  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PART = ROOT.parent / "shared" / "parts" / "voron-0" / "step" / "Hotend_Mount_Dragon.step"


def exact_image(result, levels: int = 3):
    """Triangles of the exact image and the group of each: the cut pieces, finely
    subdivided, evaluated through the lattice directly."""
    cm = result.cut
    tri, poly = pg.fan_triangles(cm.indices, cm.offsets)
    v, f = subdivide(cm.vertices, tri, levels)
    group = np.tile(result.faces.sub_group[poly], 4**levels)
    return result.lattice.evaluate(v)[f], group


def lattice_lines(lat: Lattice) -> np.ndarray:
    """(s, 2, 3) segments of the control net."""
    cp = lat.control_points
    segs = []
    for axis in range(3):
        a = np.moveaxis(cp, axis, 0)
        segs.append(np.stack([a[:-1], a[1:]], axis=-2).reshape(-1, 2, 3))
    return np.concatenate(segs)


ELEV, AZIM = 24, -58


def facing(tris: np.ndarray) -> np.ndarray:
    """(t,) bool: triangles (t, 3, 3) facing the camera (matplotlib sorts polygons by
    depth only, so back faces would show through)."""
    e, a = np.radians(ELEV), np.radians(AZIM)
    eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    return n @ eye > 0


def faces(tris: np.ndarray, colour, seamless: bool = False, **kw) -> Poly3DCollection:
    """The camera-facing triangles, shaded by their angle to the light (``seamless``:
    edged in their own colour, so that a fine triangulation shows no seams)."""
    keep = facing(tris)
    tris = tris[keep]
    colour = np.asarray(matplotlib.colors.to_rgba_array(colour))
    colour = colour[keep] if len(colour) == len(keep) else np.repeat(colour, len(tris), axis=0)
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    shade = 0.55 + 0.45 * np.clip(n @ light, 0, 1)
    colour = colour.copy()
    colour[:, :3] *= shade[:, None]
    if seamless:
        kw = {**kw, "edgecolor": colour}
    return Poly3DCollection(tris, facecolor=colour, **kw)


def colours(ids: np.ndarray):
    return plt.cm.tab20((ids * 7) % 20)


def style(ax, box, title):
    lo, hi = box
    c, r = 0.5 * (lo + hi), 0.55 * float(np.max(hi - lo))
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.view_init(elev=ELEV, azim=AZIM)
    ax.set_axis_off()
    ax.set_title(title, fontsize=9)


def cube_figure() -> Path:
    cube = trimesh.creation.box(extents=(1, 1, 1))
    cube.apply_translation((0.5, 0.5, 0.5))
    mesh = load(cube)
    lat0 = identity_lattice(mesh.bounds, (2, 2, 2), (4, 4, 4))
    lat = Lattice(lat0.degree, lat0.knots, twist(lat0.control_points, lat0.box, 2, 60.0))
    box = np.array([[-0.2, -0.2, 0.0], [1.2, 1.2, 1.0]])
    fig = plt.figure(figsize=(10, 5.4), dpi=110)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    moved = lat.evaluate(mesh.vertices)
    ax.add_collection3d(faces(moved[mesh.triangles()], "#9db4d6", edgecolor="#203050", lw=0.8))
    style(ax, box, "vertex-only FFD: 12 flat triangles")
    ax = fig.add_subplot(1, 2, 2, projection="3d")
    r = pipeline.run(mesh, lat)
    tris, group = exact_image(r, 4)
    ax.add_collection3d(faces(tris, colours(group), edgecolor="none"))
    style(ax, box, f"ffd2step: exact image, {r.face_count} trimmed B-spline faces")
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.92, wspace=0)
    path = DOCS / "exact-vs-vertex.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def panels_figure() -> Path:
    mesh = load(ROOT / "samples" / "bracket.obj")
    lat0 = identity_lattice(mesh.bounds, (2, 2, 2), (5, 5, 5))
    cp = bend(twist(lat0.control_points, lat0.box, 2, 40.0), lat0.box, 0, 30.0)
    lat = Lattice(lat0.degree, lat0.knots, cp)
    box_mode = pipeline.run(mesh, lat, patches="box")
    region = pipeline.run(mesh, lat, patches="region")
    images = lat.evaluate(mesh.vertices)
    lines = lattice_lines(lat)
    bounds = np.array(
        [np.minimum(lines.min(axis=(0, 1)), images.min(0)), np.maximum(lines.max(axis=(0, 1)), images.max(0))]
    )

    fig = plt.figure(figsize=(13.5, 8.4), dpi=100)
    tri = mesh.triangles()

    ax = fig.add_subplot(2, 3, 1, projection="3d")
    ax.add_collection3d(faces(mesh.vertices[tri], "#c8d3e6", edgecolor="#405070", lw=0.4))
    ax.add_collection3d(Line3DCollection(lines, colors="#c03030", lw=0.6))
    style(ax, bounds, f"(a) mesh, {mesh.polygon_count} polygons, and the deformed lattice")

    ax = fig.add_subplot(2, 3, 2, projection="3d")
    ax.add_collection3d(faces(images[tri], "#9db4d6", edgecolor="#203050", lw=0.4))
    style(ax, bounds, f"(b) vertex-only FFD: {len(tri)} flat triangles")

    ax = fig.add_subplot(2, 3, 3, projection="3d")
    v2, f2 = subdivide(mesh.vertices, tri, 2)
    ax.add_collection3d(faces(lat.evaluate(v2)[f2], "#9db4d6", edgecolor="#203050", lw=0.15))
    style(ax, bounds, f"(c) uniform subdivision x2, then FFD: {len(f2)} triangles")

    ax = fig.add_subplot(2, 3, 4, projection="3d")
    cm = box_mode.cut
    pieces, poly = pg.fan_triangles(cm.indices, cm.offsets)
    ax.add_collection3d(
        faces(cm.vertices[pieces], colours(box_mode.faces.sub_group[poly]), edgecolor="#202020", lw=0.3)
    )
    style(
        ax, np.array([mesh.bounds[0], mesh.bounds[1]]), f"(d) {cm.count} cut pieces, {box_mode.surfaces.count} groups"
    )

    ax = fig.add_subplot(2, 3, 5, projection="3d")
    n = 12
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    quads = []
    qcol = []
    for g in range(region.surfaces.count):
        p = region.surfaces.evaluate(g, u.ravel(), v.ravel()).reshape(n, n, 3)
        a, b, c, d = p[:-1, :-1], p[1:, :-1], p[1:, 1:], p[:-1, 1:]
        quads.append(np.stack([np.stack([a, b, c], 2), np.stack([a, c, d], 2)]).reshape(-1, 3, 3))
        qcol.append(np.full(len(quads[-1]), g))
    ax.add_collection3d(faces(np.concatenate(quads), colours(np.concatenate(qcol)), edgecolor="none"))
    style(ax, bounds, f"(e) {region.surfaces.count} untrimmed B-spline surfaces")

    ax = fig.add_subplot(2, 3, 6, projection="3d")
    tris, group = exact_image(region, 3)
    ax.add_collection3d(faces(tris, colours(group), edgecolor="none"))
    style(ax, bounds, f"(f) exact result: {region.face_count} trimmed faces (per box: {box_mode.face_count})")

    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.95, wspace=0, hspace=0.08)
    path = DOCS / "panels.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def triangulated(shape, deflection: float) -> tuple[np.ndarray, np.ndarray]:
    """Open CASCADE's triangulation of a shape's faces: triangles (t, 3, 3), outward,
    and the index of each one's face."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    BRepMesh_IncrementalMesh(shape, deflection, False, 0.2, True)
    tris, ids = [], []
    e, i = TopExp_Explorer(shape, TopAbs_FACE), 0
    while e.More():
        face = TopoDS.Face_s(e.Current())
        loc = TopLoc_Location()
        t = BRep_Tool.Triangulation_s(face, loc)
        if t is not None:
            trsf = loc.Transformation()
            nodes = np.array(
                [[p.X(), p.Y(), p.Z()] for p in (t.Node(k).Transformed(trsf) for k in range(1, t.NbNodes() + 1))]
            )
            idx = np.array([t.Triangle(k).Get() for k in range(1, t.NbTriangles() + 1)]) - 1
            if face.Orientation() == TopAbs_REVERSED:
                idx = idx[:, ::-1]
            tris.append(nodes[idx])
            ids.append(np.full(len(idx), i))
        e.Next()
        i += 1
    return np.concatenate(tris), np.concatenate(ids)


def part_figure() -> Path | None:
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    from ffd2step.app.cad_conversion import convert_part, part_lattice
    from ffd2step.occ_impl.inspection import faces_of
    from ffd2step.settings import Settings

    if not PART.exists():
        print(f"{PART} is absent: docs/cad-part.png not redrawn")
        return None
    settings = Settings(deformations=(("twist", "z:30"), ("bend", "x:20")))
    c = convert_part(PART, settings=settings)
    kinds = [str(BRepAdaptor_Surface(f).GetType()).split("_")[-1] for f in faces_of(c.shape)]
    palette = {"Plane": "#c8d3e6", "Cylinder": "#e6c88c", "Cone": "#9fd49f", "Torus": "#e6a0a0",
               "Sphere": "#c0a0e6", "BSplineSurface": "#e6e08c"}  # fmt: skip
    names = {"Plane": "planes", "Cylinder": "cylinders", "Cone": "cones", "Torus": "tori", "Sphere": "spheres",
             "BSplineSurface": "B-splines"}  # fmt: skip
    counts = ", ".join(f"{kinds.count(k)} {names[k]}" for k in palette if k in kinds)
    net = lattice_lines(part_lattice(c.shape, Settings()))
    diag = float(np.linalg.norm(np.ptp(c.lattice.control_points.reshape(-1, 3), axis=0)))
    before, ib = triangulated(c.shape, 2e-4 * diag)
    after, ia = triangulated(c.result.shape, 2e-4 * diag)
    lines = lattice_lines(c.lattice)
    every = np.concatenate([lines.reshape(-1, 3), net.reshape(-1, 3)])
    bounds = np.array([every.min(axis=0), every.max(axis=0)])
    col = np.array([matplotlib.colors.to_rgba(palette.get(k, "#cccccc")) for k in kinds])
    fig = plt.figure(figsize=(12, 5), dpi=100)
    for k, (tris, ids, net_lines, title) in enumerate(
        (
            (before, ib, net, f"(a) {PART.name}: {len(kinds)} faces ({counts})"),
            (after, ia, lines, f"(b) twisted 30° about z, bent 20° about x: {len(kinds)} exact B-spline faces"),
        )
    ):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.add_collection3d(faces(tris, col[ids], seamless=True, linewidth=0.3))
        ax.add_collection3d(Line3DCollection(net_lines, colors="#c03030", lw=0.5, alpha=0.6))
        style(ax, bounds, title)
        ax.set_box_aspect(None, zoom=1.35)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.94, wspace=0)
    path = DOCS / "cad-part.png"
    fig.savefig(path)
    plt.close(fig)
    return path


FIGURES = {"exact-vs-vertex": cube_figure, "panels": panels_figure, "cad-part": part_figure}


def main(argv: list[str] | None = None) -> None:
    """Every figure, or those named (``python scripts/figures.py cad-part``)."""
    names = sys.argv[1:] if argv is None else argv
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise SystemExit(f"unknown figure {unknown[0]!r}; choose from {', '.join(FIGURES)}")
    DOCS.mkdir(exist_ok=True)
    for name in names or FIGURES:
        path = FIGURES[name]()
        if path is not None:
            print(path)


if __name__ == "__main__":
    main()
