"""CAD parts: every STEP part of ``../shared/parts/voron-0/step`` through ``ffd2step
convert PART.step`` under a twist plus bend (the CAD default lattice: a Bézier one over
the part's box), each in a process of its own; beside it, where the part has an STL
export, the same part through its STL (the mesh path) under the same lattice.

What the table states is read from the files here, with Open CASCADE directly, not
taken from the converter's report: the faces of the input and of the file read back by
surface type (``BRepAdaptor_Surface::GetType``), the largest degrees of the faces read
back, validity (``BRepCheck_Analyzer``), closed shells (``BRep_Tool::IsClosed``) and
solids. The deviation is measured here too: points inside each input face, through its
own surface, mapped by the lattice (``Lattice.deform``), against the face of the file
read back in the same place (the converter keeps the input's face order), by
``BRepExtrema_DistShapeShape``. A face counts as exact when all its points lie on its
image to :data:`EXACT_REL` of the diagonal. FreeCAD 0.20 reads every result, and runs
``check(True)`` on the parts :attr:`CadCases.freecad` names.

The STL is placed in the STEP part's frame first (Fusion 360 exports them in other
placements: the one of the 24 axis rotations, translated box centre onto box centre,
that puts the STL's vertices nearest the part's faces, then a least-squares
translation), so that both go through the very same lattice (``--lattice``). The mesh
path's faces are the exact images of the STL's triangles (its own read-back check), so
its deviation from the deformed part is that of the facets carried through the lattice:
``|F(p) - F(q)|`` for p on the part's faces and q the STL's point nearest p (an upper
bound on the distance to the deformed facets).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from itertools import permutations, product
from pathlib import Path

import numpy as np

from .cases import CadCases
from .common import freecad_probe, progress
from .large import CHILD
from .markdown import lines, section, table
from .parts import PARTS, files_named
from .schema import CadRow

STEPS = PARTS / "step"
#: Points sampled inside each input face, for the deviation and the per-type counts.
PER_FACE = 3
#: A face is exact when its sampled points lie on its image to this much of the diagonal.
EXACT_REL = 1e-9
#: Points sampled on the part for placing its STL and for the mesh path's deviation.
STL_SAMPLES = 4000

SURFACE_NAMES = {
    "GeomAbs_Plane": "plane",
    "GeomAbs_Cylinder": "cylinder",
    "GeomAbs_Cone": "cone",
    "GeomAbs_Sphere": "sphere",
    "GeomAbs_Torus": "torus",
    "GeomAbs_BezierSurface": "Bézier",
    "GeomAbs_BSplineSurface": "B-spline",
    "GeomAbs_SurfaceOfRevolution": "revolution",
    "GeomAbs_SurfaceOfExtrusion": "extrusion",
    "GeomAbs_OffsetSurface": "offset",
    "GeomAbs_OtherSurface": "other",
}


def step_files(cases: CadCases) -> list[Path]:
    """The STEP parts of the cases that are present, sorted by name."""
    return files_named(STEPS, "*.step", cases.parts)


def plan(cases: CadCases, repeat: int) -> list[str]:
    out = []
    for path in step_files(cases) or [STEPS / "(absent)"]:
        fc = ", FreeCAD check(True)" if path.stem in cases.freecad else ""
        out.append(f"{path.stem}: {' '.join(cases.args)}, a process, FreeCAD Part.read{fc}")
        if path.stem in cases.stl:
            out.append(f"{path.stem} through {cases.stl[path.stem]}.stl: the same lattice, a process")
    return out


# --- reading files with Open CASCADE directly -------------------------------------------


def read_step(path: Path):
    """The shape of a STEP file (Open CASCADE's reader, its default unit: mm)."""
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPControl import STEPControl_Reader

    reader = STEPControl_Reader()
    if reader.ReadFile(str(path)) != IFSelect_RetDone:
        raise RuntimeError(f"Open CASCADE cannot read {path}")
    reader.TransferRoots()
    return reader.OneShape()


def shapes(of, kind) -> list:
    from OCP.TopExp import TopExp_Explorer

    out, e = [], TopExp_Explorer(of, kind)
    while e.More():
        out.append(e.Current())
        e.Next()
    return out


def faces(of) -> list:
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopoDS import TopoDS

    return [TopoDS.Face_s(f) for f in shapes(of, TopAbs_FACE)]


def face_types(fs: list) -> list[str]:
    """Each face's surface type, as the table names it."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    return [SURFACE_NAMES.get(str(BRepAdaptor_Surface(f).GetType()).split(".")[-1], "other") for f in fs]


def facts(shape) -> dict:
    """Faces by type, the largest (u, v) degrees of the B-spline and Bézier faces,
    validity, solids, and whether every shell is closed."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.GeomAbs import GeomAbs_BezierSurface, GeomAbs_BSplineSurface
    from OCP.TopAbs import TopAbs_SHELL, TopAbs_SOLID

    fs = faces(shape)
    degree = [0, 0]
    for f in fs:
        s = BRepAdaptor_Surface(f)
        if s.GetType() in (GeomAbs_BSplineSurface, GeomAbs_BezierSurface):
            degree = [max(degree[0], s.UDegree()), max(degree[1], s.VDegree())]
    shells = shapes(shape, TopAbs_SHELL)
    return {
        "faces": fs,
        "types": face_types(fs),
        "degree": degree,
        "valid": BRepCheck_Analyzer(shape).IsValid(),
        "solids": len(shapes(shape, TopAbs_SOLID)),
        "closed": bool(shells) and all(BRep_Tool.IsClosed_s(s) for s in shells),
    }


def by_type(types: list[str], keep=None) -> dict[str, int]:
    """Counts per type (of the faces ``keep`` marks, all by default), most first."""
    out: dict[str, int] = {}
    for i, t in enumerate(types):
        if keep is None or keep[i]:
            out[t] = out.get(t, 0) + 1
    return dict(sorted(out.items(), key=lambda kv: (-kv[1], kv[0])))


def inside_points(f, n: int, rng) -> np.ndarray:
    """Up to ``n`` points inside a face (random (u, v) in its bounds that the face
    classifier puts IN), through its own surface."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepClass import BRepClass_FaceClassifier
    from OCP.BRepTools import BRepTools
    from OCP.gp import gp_Pnt2d
    from OCP.TopAbs import TopAbs_IN

    s = BRepAdaptor_Surface(f)
    u0, u1, v0, v1 = BRepTools.UVBounds_s(f)
    out = []
    for _ in range(60 * n):
        if len(out) == n:
            break
        u, v = rng.uniform(u0, u1), rng.uniform(v0, v1)
        if BRepClass_FaceClassifier(f, gp_Pnt2d(u, v), 1e-9).State() == TopAbs_IN:
            p = s.Value(u, v)
            out.append((p.X(), p.Y(), p.Z()))
    return np.array(out).reshape(-1, 3)


def distance(point: np.ndarray, face) -> float:
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Pnt

    d = BRepExtrema_DistShapeShape(BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, point))).Vertex(), face)
    return d.Value() if d.IsDone() else float("inf")


def diagonal(shape) -> float:
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.AddOptimal_s(shape, box, False, False)
    x0, y0, z0, x1, y1, z1 = box.Get()
    return float(np.linalg.norm([x1 - x0, y1 - y0, z1 - z0]))


def face_deviations(inp: list, out: list, lattice, diag: float, seed: int = 0) -> np.ndarray:
    """Per input face, the largest distance / diagonal of its mapped points from the
    face of the same index read back (inf where the file has no such face)."""
    rng = np.random.default_rng(seed)
    dev = np.full(len(inp), np.inf)
    for i, f in enumerate(inp):
        if i >= len(out):
            break
        pts = inside_points(f, PER_FACE, rng)
        if len(pts):
            dev[i] = max(distance(p, out[i]) for p in lattice.deform(pts)) / diag
    return dev


# --- the STL in the part's frame ---------------------------------------------------------


def rotations() -> list[np.ndarray]:
    """The 24 rotations that map axes onto axes."""
    out = []
    for perm in permutations(range(3)):
        for signs in product((1, -1), repeat=3):
            r = np.zeros((3, 3))
            r[range(3), perm] = signs
            if np.linalg.det(r) > 0:
                out.append(r)
    return out


def nearest_on_mesh(tris: np.ndarray, points: np.ndarray, k: int = 32) -> np.ndarray:
    """The points of the triangles (t, 3, 3) nearest ``points``: the nearest among the
    ``k`` triangles of nearest centroid bounds the distance, then every triangle whose
    bounding box is within that bound is tried."""
    from scipy.spatial import cKDTree
    from trimesh.triangles import closest_point

    k = min(k, len(tris))
    _, cand = cKDTree(tris.mean(axis=1)).query(points, k=k)
    cand = cand.reshape(len(points), k)
    q = closest_point(tris[cand.ravel()], np.repeat(points, k, axis=0)).reshape(len(points), k, 3)
    d = np.linalg.norm(q - points[:, None], axis=2)
    best = np.argmin(d, axis=1)
    out, bound = q[np.arange(len(points)), best], d[np.arange(len(points)), best]
    lo, hi = tris.min(axis=1), tris.max(axis=1)
    for s in range(0, len(points), 64):
        p = points[s : s + 64]
        gap = np.linalg.norm(np.maximum(np.maximum(lo[None] - p[:, None], p[:, None] - hi[None]), 0), axis=2)
        i, t = np.nonzero(gap <= bound[s : s + 64, None] * (1 + 1e-12))
        if not len(i):
            continue
        qi = closest_point(tris[t], p[i])
        di = np.linalg.norm(qi - p[i], axis=1)
        for j in np.unique(i):  # the nearest of each point's candidates
            sel = np.nonzero(i == j)[0]
            m = sel[np.argmin(di[sel])]
            if di[m] < bound[s + j]:
                out[s + j], bound[s + j] = qi[m], di[m]
    return out


def place(vertices: np.ndarray, part_points: np.ndarray, part_box: np.ndarray) -> tuple[np.ndarray, float]:
    """The STL's vertices in the part's frame, and the median distance of the part's
    points from the nearest vertex after placing."""
    from scipy.spatial import cKDTree

    centre = 0.5 * (part_box[0] + part_box[1])
    best = None
    for r in rotations():
        v = vertices @ r.T
        v = v + centre - 0.5 * (v.min(axis=0) + v.max(axis=0))
        d = cKDTree(v).query(part_points)[0]
        score = float(np.median(d))
        if best is None or score < best[1]:
            best = (v, score)
    return best


def align(mesh_path: Path, shape, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The STL's (vertices, faces) in the part's frame, the part's sampled points, and
    the median distance of those from the placed triangles."""
    import trimesh

    m = trimesh.load(mesh_path, force="mesh", process=False)
    fs = faces(shape)
    per = max(1, STL_SAMPLES // len(fs))
    pts = np.concatenate([inside_points(f, per, rng) for f in fs])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    v, _ = place(np.asarray(m.vertices, dtype=float), pts, np.array([lo, hi]))
    f = np.asarray(m.faces)
    for _ in range(2):  # least-squares translation onto the part
        q = nearest_on_mesh(v[f], pts)
        v = v + (pts - q).mean(axis=0)
    q = nearest_on_mesh(v[f], pts)
    return v, f, pts, float(np.median(np.linalg.norm(pts - q, axis=1)))


def write_obj(path: Path, v: np.ndarray, f: np.ndarray) -> None:
    rows = [f"v {x!r} {y!r} {z!r}" for x, y, z in v.tolist()]
    rows += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f.tolist()]
    path.write_text("\n".join(rows) + "\n")


# --- the runs ------------------------------------------------------------------------------


def child(args: list[str]) -> tuple[dict, str]:
    """``ffd2step`` in a process of its own: (exit code, wall seconds, peak RSS MB), stderr."""
    proc = subprocess.run([sys.executable, "-c", CHILD, *args], capture_output=True, text=True)
    out = proc.stdout.strip().splitlines()
    got = json.loads(out[-1]) if out else {"rc": proc.returncode}
    return got, proc.stderr.strip()


def lattice_of(shape, cases: CadCases):
    """The lattice ``convert`` makes over the part with the cases' options (the CAD default)."""
    from ffd2step.app.cad_conversion import part_lattice
    from ffd2step.settings import Settings

    pairs = tuple((cases.args[i].removeprefix("--"), cases.args[i + 1]) for i in range(0, len(cases.args), 2))
    return part_lattice(shape, Settings(deformations=pairs))


def freecad_cells(path: Path, check: bool, prefix: str = "freecad") -> dict:
    """FreeCAD's view of a file (``prefix`` "input" for the input part: its check only)."""
    seen = freecad_probe(path, check=check)
    if seen is None:
        return {}
    if "error" in seen:
        return {f"{prefix}_check": seen["error"][:200]} if prefix == "input" else {
            "freecad_valid": False, "freecad_check": seen["error"][:200]}  # fmt: skip
    out = {f"{prefix}_check": seen.get("check"), f"{prefix}_check_kinds": seen.get("check_kinds")}
    if prefix == "freecad":
        out.update(freecad_valid=seen.get("valid"), freecad_solids=seen.get("solids"))
    return out


def run_step(path: Path, cases: CadCases, tmp: Path) -> CadRow:
    from ffd2step.occ_impl.cad import read_part

    out, rep = tmp / f"{path.stem}.step", tmp / f"{path.stem}.json"
    got, err = child(["convert", str(path), "-o", str(out), *cases.args, "--report", str(rep), "--quiet"])
    report = json.loads(rep.read_text()) if rep.exists() else {}
    inp = read_step(path)
    fin = facts(inp)
    row = {
        "part": path.stem,
        "path": "STEP",
        "rc": got.get("rc"),
        "seconds": got.get("wall_s"),
        "peak_rss_mb": got.get("peak_rss_mb"),
        "faces_in": by_type(fin["types"]),
        "input_solids": fin["solids"],
        "reported": {k: v for k, v in report.get("faces_by_type", {}).items()},
        "reported_deviation_rel": None,
        "error": None if got.get("rc") == 0 else (err.splitlines() or [""])[-1][:200],
    }
    if report.get("max_deviation") is not None:
        row["reported_deviation_rel"] = report["max_deviation"] / report["bbox_diagonal"]
    written = out if out.exists() else out.with_name(out.stem + ".invalid.step")
    if written.exists():
        back = facts(read_step(written))
        lattice = lattice_of(read_part(path), cases)
        dev = face_deviations(fin["faces"], back["faces"], lattice, diagonal(inp))
        exact = dev <= EXACT_REL
        row.update(
            faces_out=by_type(back["types"]),
            exact=by_type(fin["types"], exact),
            split=max(0, len(back["faces"]) - len(fin["faces"])),
            max_degree=back["degree"],
            step_mb=written.stat().st_size / 1e6,
            deviation_rel=float(dev.max()),
            valid=back["valid"],
            closed=back["closed"],
            solids=back["solids"],
        )
        del back
        row.update(freecad_cells(written, path.stem in cases.freecad))
        if path.stem in cases.freecad:
            row.update(freecad_cells(path, True, "input"))
    for f in (out, rep, written):
        f.unlink(missing_ok=True)
    return CadRow(**row)


def run_stl(path: Path, stl: Path, cases: CadCases, tmp: Path) -> CadRow:
    from ffd2step.io.lattice_json import write_lattice
    from ffd2step.occ_impl.cad import part_bounds, read_part

    shape = read_part(path)
    rng = np.random.default_rng(1)
    v, f, pts, placed = align(stl, shape, rng)
    lattice = lattice_of(shape, cases)
    # the facets stand out of the part's box (the lattice's) by up to their own error:
    # those vertices are moved onto the box, a lattice's moved face being no place to cross
    box = part_bounds(shape)
    inside = np.clip(v, box[0], box[1])
    clamped = float(np.abs(inside - v).max())
    v = inside
    mesh, lat = tmp / f"{stl.stem}.obj", tmp / f"{stl.stem}.lattice.json"
    write_obj(mesh, v, f)
    write_lattice(lattice, lat)
    out, rep = tmp / f"{stl.stem}.step", tmp / f"{stl.stem}.json"
    got, err = child(["convert", str(mesh), "-o", str(out), "--lattice", str(lat), "--report", str(rep), "--quiet"])
    q = nearest_on_mesh(v[f], pts)
    dev = np.linalg.norm(lattice.deform(pts) - lattice.deform(q), axis=1) / diagonal(shape)
    row = {
        "part": path.stem,
        "path": "STL",
        "source": stl.stem,
        "triangles": len(f),
        "placed_rel": placed / diagonal(shape),
        "clamped_rel": clamped / diagonal(shape),
        "rc": got.get("rc"),
        "seconds": got.get("wall_s"),
        "peak_rss_mb": got.get("peak_rss_mb"),
        "faces_in": {"triangle": len(f)},
        "input_solids": facts(shape)["solids"],
        "deviation_rel": float(dev.max()),
        "error": None if got.get("rc") == 0 else (err.splitlines() or [""])[-1][:200],
    }
    written = out if out.exists() else out.with_name(out.stem + ".invalid.step")
    if written.exists():
        back = facts(read_step(written))
        row.update(
            faces_out=by_type(back["types"]),
            max_degree=back["degree"],
            step_mb=written.stat().st_size / 1e6,
            valid=back["valid"],
            closed=back["closed"],
            solids=back["solids"],
        )
        del back
        row.update(freecad_cells(written, False))
    for p in (mesh, lat, out, rep, written):
        p.unlink(missing_ok=True)
    return CadRow(**row)


def run(cases: CadCases, repeat: int) -> list[CadRow]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in step_files(cases):
            rows.append(run_step(path, cases, Path(tmp)))
            r = rows[-1]
            progress(
                f"cad {r.part}: exit {r.rc}, {sum(r.faces_in.values())} -> {sum((r.faces_out or {}).values())} faces, "
                f"deviation {r.deviation_rel}, {r.seconds or 0:.1f} s, FreeCAD {r.freecad_valid} "
                f"{check_cell(r.freecad_check, r.freecad_check_kinds)}"
            )
            stl = PARTS / f"{cases.stl.get(path.stem, '')}.stl"
            if path.stem in cases.stl and stl.exists():
                rows.append(run_stl(path, stl, cases, Path(tmp)))
                r = rows[-1]
                progress(
                    f"cad {r.part} STL: exit {r.rc}, {sum((r.faces_out or {}).values())} faces, placed to "
                    f"{r.placed_rel:.1e}, clamped {r.clamped_rel:.1e}, deviation {r.deviation_rel:.1e}, {r.seconds or 0:.1f} s"
                )
    return rows


# --- the table -----------------------------------------------------------------------------

SHORT = {"plane": "P", "cylinder": "C", "cone": "K", "sphere": "S", "torus": "T", "B-spline": "B", "triangle": "tri"}


def counts(d: dict | None) -> str:
    """``{"plane": 34, "cylinder": 9}`` -> "34 P, 9 C"; "-" where there is nothing."""
    if not d:
        return "-"
    return ", ".join(f"{n} {SHORT.get(k, k)}" for k, n in d.items())


def _yes(v) -> str:
    return "-" if v is None else ("yes" if v else "NO")


def _right(r: CadRow) -> bool:
    ok = r.rc == 0 and r.valid and r.closed and r.solids == r.input_solids
    if r.path == "STEP":
        ok = ok and r.deviation_rel is not None and r.deviation_rel <= EXACT_REL and r.exact == r.faces_in
        ok = ok and _reported(r) == r.exact
    return bool(ok)


def _reported(r: CadRow) -> dict:
    """The converter's own exact counts, under the table's type names."""
    names = {"Plane": "plane", "CylindricalSurface": "cylinder", "ConicalSurface": "cone",
             "SphericalSurface": "sphere", "ToroidalSurface": "torus", "BSplineSurface": "B-spline",
             "BezierSurface": "Bézier", "SurfaceOfRevolution": "revolution",
             "SurfaceOfLinearExtrusion": "extrusion"}  # fmt: skip
    got = {names.get(k, k): v["exact"] for k, v in (r.reported or {}).items() if v.get("exact")}
    return dict(sorted(got.items(), key=lambda kv: (-kv[1], kv[0])))


def check_cell(text: str | None, kinds: dict | None) -> str:
    """check(True)'s outcome: "ok", or its faults counted, "GeomAbs_C0: 23 edges, 13 faces"."""
    if not text:
        return "-"
    if text == "ok" or not kinds:
        return text if text == "ok" else " ".join(text.split())[:80].replace("|", "/")
    by: dict[str, dict[str, int]] = {}
    for line, n in kinds.items():
        where, _, what = line.removeprefix("Error in ").partition(":")
        what = what.strip().removeprefix("BOPAlgo").strip(" _")
        by.setdefault(what, {})[where.strip().lower()] = n
    return "; ".join(
        f"{what}: " + ", ".join(f"{n} {w}{'s' if n != 1 else ''}".replace("vertexs", "vertices") for w, n in ws.items())
        for what, ws in by.items()
    )


def render(rows: list[CadRow]) -> str:
    from .cases import FULL

    cases = FULL.cad
    intro = (
        "Every STEP part of `../shared/parts/voron-0/step` (Fusion 360 exports through ST-Developer) through "
        f"`ffd2step convert PART.step -o OUT.step {' '.join(cases.args)}` in a process of its own, verification "
        "included, with the CAD default lattice (degree 2x2x2, a Bézier lattice of 3x3x3 control points over the "
        "part's box: no knot plane crosses a face, so nothing is split or fitted); beside it (*STL*) the same part "
        "through its STL export, the mesh path, under the very same lattice (the STL placed in the STEP part's "
        "frame first: Fusion exports them in another placement; *placed*: the median distance of points of the "
        "part's faces from the placed STL, over the diagonal; its vertices outside the part's box, the lattice's, "
        "moved onto it: by at most *clamped*, over the diagonal, less than the facets' own error). Everything but *s* and *peak MB* is read from the "
        "files here with Open CASCADE directly (`scripts/bench/cad.py`), not from the converter's report: *faces "
        "in* and *faces out* by surface type (`BRepAdaptor_Surface::GetType`: P plane, C cylinder, K cone, T "
        "torus, S sphere, B B-spline; every deformed face is a B-spline), *exact* the input faces whose image is "
        f"exact, by the input face's type: {PER_FACE} points inside each input face, through its own surface, "
        f"mapped by the lattice, on the face of the file read back in the same place to {EXACT_REL:g} of the "
        "diagonal (`BRepExtrema_DistShapeShape`); *split* and *fitted* the faces made past one per input face and "
        "the faces fitted to a tolerance (the converter's report agrees on every count, or the row is not right); "
        "*max degree* the largest (u, v) degrees of the faces read back; *deviation* the largest of those "
        "distances over the diagonal (STL: |F(p) − F(q)| over points p of the part's faces, q the STL's point "
        "nearest p, F the lattice: the facets' error carried through it, an upper bound on the distance to the "
        "deformed facets); *valid* BRepCheck, *closed* every shell closed (`BRep_Tool::IsClosed`), *solids* read "
        "back against the input's; *FreeCAD*: FreeCAD 0.20's `Part.read`, `isValid` and solids; *check(True)* "
        f"FreeCAD's full BOPAlgo check on {len(cases.freecad)} parts, its faults counted, and beside it the same "
        "check of the input part itself (`GeomAbs_C0`: B-spline knots of full multiplicity; the composed "
        "curves and surfaces are C1 or better, so a result has only its input's: `docs/design.md`, \"CAD "
        'parts", "Continuity"). PyGeM\'s CAD FFD (`pygem.cad`) is not measured: it needs pythonocc-core, '
        "which is not on the package index (`pip download pythonocc-core`: no matching distribution; it is "
        "published on conda-forge only)."
    )
    out = section("CAD parts", intro)
    cells = []
    for r in rows:
        exact = "-" if r.path == "STL" else f"{sum((r.exact or {}).values())}"
        fc = "-" if r.freecad_valid is None else f"{'valid' if r.freecad_valid else 'NOT valid'}, {r.freecad_solids}"
        cells.append(
            [r.part if r.path == "STEP" else "", r.path if r.path == "STEP" else f"STL ({r.triangles} triangles)",
             counts(r.faces_in), counts(r.faces_out), exact, "-" if r.path == "STL" else r.split,
             "-" if r.path == "STL" else r.fitted, "-" if r.max_degree is None else "x".join(map(str, r.max_degree)),
             "-" if r.step_mb is None else f"{r.step_mb:.2f}", f"{r.seconds or 0:.1f}", f"{r.peak_rss_mb or 0:.0f}",
             "-" if r.deviation_rel is None else f"{r.deviation_rel:.1e}",
             "-" if r.placed_rel is None else f"{r.placed_rel:.1e}",
             "-" if r.clamped_rel is None else f"{r.clamped_rel:.1e}", _yes(r.valid), _yes(r.closed),
             f"{r.solids}/{r.input_solids}", fc, check_cell(r.freecad_check, r.freecad_check_kinds),
             check_cell(r.input_check, r.input_check_kinds), "yes" if _right(r) else "NO"]
        )  # fmt: skip
    out += table(
        "part|path|faces in|faces out|exact>|split>|fitted>|max degree>|STEP MB>|s>|peak MB>|deviation>|placed>|clamped>|"
        "valid|closed|solids>|FreeCAD|check(True)|input's check(True)|right",
        cells,
    )
    wrong = [f"{r.part} ({r.path}): {r.error or 'see the row'}" for r in rows if not _right(r)]
    if wrong:
        out += ["", "Not right: " + "; ".join(wrong) + "."]
    return lines(out)
