"""Benchmarks: core throughput, the cost of a conversion per face,
patch modes, the baselines against the paper's Table 2 lattices, large meshes, FreeCAD.

Writes docs/benchmarks.md and docs/benchmarks.json. Figures are medians over
--repeat runs, measured here and now; ratios are taken side by side in one run.

  python scripts/bench.py                       # everything (about an hour on 2 cores)
  python scripts/bench.py --quick               # smaller meshes, fewer repeats
  python scripts/bench.py --sections patches    # redo some sections of an existing JSON

Core throughput: sub-polygons per second through cutting + grouping + interpolation
(the paper's implementation: about 2,100 per second, Table 2, Fig. 13 row, 2002).
Conversion: time per face of each stage, and Open CASCADE's own write + read of
the very same shape, measured right after it in the same process.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from freecad_runner import FreeCADError, freecad_read, freecadcmd  # noqa: E402

import ffd2step  # noqa: E402
from ffd2step import core, polygons, sampling  # noqa: E402
from ffd2step.deform import noise, twist  # noqa: E402
from ffd2step.lattice import Lattice, identity_lattice  # noqa: E402
from ffd2step.mesh import clean, edge_pairs  # noqa: E402
from ffd2step.occ_impl import plain_round_trip  # noqa: E402

MESHES = ROOT.parent / "shared" / "meshes"


def deformed(mesh, counts=(6, 6, 6), degree=(2, 2, 2)) -> Lattice:
    lat = identity_lattice(mesh.bounds, degree, counts)
    cp = noise(twist(lat.control_points, lat.box, 2, 30.0), lat.box, 0.01, 1)
    return Lattice(lat.degree, lat.knots, cp)


def load(name: str):
    path = MESHES / f"{name}.obj" if not name.startswith("samples/") else ROOT / name
    return ffd2step.load(path) if path.exists() else None


def subset(mesh, count: int):
    """A connected open patch of ``count`` polygons of a mesh, for size scaling on one
    geometry: rings of edge neighbours grown from polygon 0 (the first ``count`` in
    file order would be hundreds of scattered pieces, each its own shell and STEP product)."""
    pairs = edge_pairs(len(mesh.vertices), mesh.indices, mesh.offsets)[0]
    pairs = np.concatenate([pairs, pairs[:, ::-1]])
    taken = np.zeros(mesh.polygon_count, dtype=bool)
    taken[0] = True
    rings = [np.array([0])]
    while taken.sum() < count:
        ring = np.unique(pairs[taken[pairs[:, 0]] & ~taken[pairs[:, 1]], 1])
        if not len(ring):
            raise ValueError(f"the component of polygon 0 has fewer than {count} polygons")
        taken[ring] = True
        rings.append(ring)
    keep = np.zeros(mesh.polygon_count, dtype=bool)
    keep[np.concatenate(rings)[:count]] = True
    indices, offsets = polygons.select(mesh.indices, mesh.offsets, keep)
    return clean(mesh.vertices, indices, offsets, where="subset")


def bench_core(names, repeat) -> list[dict]:
    """Core throughput in the paper's terms (per-box mode: its sub-polygons per
    second), and the region mode's core time on the same lattice next to it."""
    rows = []
    for name in names:
        mesh = load(name)
        if mesh is None:
            continue
        lat = deformed(mesh)
        row = {"mesh": name, "polygons": mesh.polygon_count}
        for mode in ("box", "region"):
            times, stages = [], []
            for _ in range(repeat):
                t = time.perf_counter()
                r = core.deform(mesh, lat, patches=mode)
                times.append(time.perf_counter() - t)
                stages.append(r.timings)
            med = statistics.median(times)
            if mode == "box":
                row.update(
                    {
                        "sub_polygons": r.cut.count,
                        "patches": r.surfaces.count,
                        "core_s": med,
                        "cutting_s": statistics.median(s["cutting"] for s in stages),
                        "grouping_s": statistics.median(s["grouping"] for s in stages),
                        "interpolation_s": statistics.median(s["interpolation"] for s in stages),
                        "sub_polygons_per_s": r.cut.count / med,
                    }
                )
            else:
                row.update({"region_core_s": med, "region_faces": r.face_count})
        rows.append(row)
        print(f"core {name}: {row['sub_polygons_per_s']:.0f} sub-polygons/s", file=sys.stderr)
    return rows


def bench_conversion(cases, repeat) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, mesh in cases:
            lat = deformed(mesh)
            runs = []
            # the largest cases (tens of thousands of faces, hundreds of MB of STEP) once
            for i in range(repeat if mesh.polygon_count <= 25000 else 1):
                # alternate which goes first: the first STEP read in a process runs cold
                if i % 2:
                    w, r = plain_round_trip(ffd2step.convert(mesh, lat).shape, Path(tmp) / "plain.step")
                t0 = time.perf_counter()
                c = ffd2step.convert(mesh, lat)
                rep = c.write_step(Path(tmp) / "out.step", samples=2000)
                total = time.perf_counter() - t0
                assert rep.passed, rep.failures
                if not i % 2:
                    w, r = plain_round_trip(c.shape, Path(tmp) / "plain.step")
                runs.append((total, dict(c.timings), w, r, (Path(tmp) / "out.step").stat().st_size))
            faces = c.core.face_count
            med = lambda xs: statistics.median(xs)  # noqa: E731
            total = med(x[0] for x in runs)
            occ = med(x[2] + x[3] for x in runs)
            stage = {
                k: med(x[1][k] for x in runs) / faces * 1e3 for k in ("core", "brep", "step_write", "reload", "checks")
            }
            rows.append(
                {
                    "mesh": label,
                    "triangles": mesh.polygon_count,
                    "faces": faces,
                    "ms_per_face": {**stage, "total": total / faces * 1e3},
                    "occ_write_read_ms_per_face": occ / faces * 1e3,
                    "ratio_total_to_occ": med(x[0] / (x[2] + x[3]) for x in runs),
                    "step_bytes": runs[-1][4],
                    "max_deviation_rel": rep.max_deviation / rep.bbox_diagonal,
                }
            )
            print(
                f"convert {label}: {rows[-1]['ms_per_face']['total']:.2f} ms/face, x{rows[-1]['ratio_total_to_occ']:.2f} of OCCT",
                file=sys.stderr,
            )
    return rows


# Peak memory is VmHWM of the child's own address space: ru_maxrss would carry the
# parent's peak over through fork and exec.
LARGE_RUN = """
import json, sys, time
from ffd2step.cli import main
t = time.perf_counter()
rc = main(sys.argv[1:])
hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM:"))
print(json.dumps({"rc": rc, "wall_s": time.perf_counter() - t, "peak_rss_mb": hwm / 1024}))
"""


def bench_large(names) -> list[dict]:
    """Large meshes end to end through the command line, each in its own
    process so that its peak memory is its own."""
    import subprocess

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            path = MESHES / f"{name}.obj"
            if not path.exists():
                continue
            rep = Path(tmp) / "r.json"
            args = [
                "convert",
                str(path),
                "-o",
                str(Path(tmp) / "o.step"),
                "--points",
                "6",
                "6",
                "6",
                "--twist",
                "z:30",
                "--noise",
                "0.01:1",
                "--report",
                str(rep),
                "--quiet",
            ]
            proc = subprocess.run([sys.executable, "-c", LARGE_RUN, *args], capture_output=True, text=True)
            run = json.loads(proc.stdout.strip().splitlines()[-1])
            report = json.loads(rep.read_text())
            rows.append(
                {
                    "mesh": name,
                    "triangles": report["input"]["polygons"],
                    "faces": report["faces"],
                    "rc": run["rc"],
                    "wall_s": run["wall_s"],
                    "ms_per_face": run["wall_s"] / report["faces"] * 1e3,
                    "peak_rss_mb": run["peak_rss_mb"],
                    "step_mb": report["step_bytes"] / 1e6,
                    "verified": report["verified"],
                }
            )
            print(
                f"large {name}: {rows[-1]['ms_per_face']:.2f} ms/face, {rows[-1]['peak_rss_mb']:.0f} MB peak",
                file=sys.stderr,
            )
    return rows


def freecad_probe(path: Path, check: bool = False) -> dict | None:
    """Open a STEP file in ``freecadcmd`` as a FreeCAD user would (scripts/freecad_runner.py):
    None where FreeCAD is absent, ``{"error": ...}`` where it printed no result."""
    if freecadcmd() is None:
        return None
    try:
        return freecad_read(path, check=check)
    except FreeCADError as exc:
        return {"error": str(exc)}


def bench_freecad(names) -> list[dict]:
    """What opening our files costs a FreeCAD user (Part.read, FreeCAD's own OCCT)."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            mesh = load(name)
            if mesh is None:
                continue
            path = Path(tmp) / f"{name}.step"
            c = ffd2step.convert(mesh, deformed(mesh))
            c.write_step(path)
            got = freecad_probe(path)
            if got is None:
                return []
            rows.append(
                {
                    "mesh": name,
                    "faces": got["faces"],
                    "read_s": got["read_s"],
                    "ms_per_face": got["read_s"] / got["faces"] * 1e3,
                    "valid": got["valid"],
                    "solids": got["solids"],
                }
            )
            print(f"freecad {name}: {rows[-1]['ms_per_face']:.2f} ms/face", file=sys.stderr)
    return rows


MEASURE_MESHES = ("samples/bracket.obj", "fandisk", "rocker-arm", "cow")
#: strong deformations of a degree 2x2x2, 4x5x4 lattice: every control point moved up to
#: 0.05 of the diagonal, or a quarter turn about z
MEASURE_DEFORMATIONS = {
    "noise 0.05": lambda cp, box: noise(cp, box, 0.05, 1),
    "twist 90": lambda cp, box: twist(cp, box, 2, 90.0),
}


def bench_measures(names, patches: str = "region") -> list[dict]:
    """Area and volume of default ``convert`` files as their users measure them: Open
    CASCADE's default integration of the file read back (what CadQuery's ``Volume()`` and
    build123d's ``volume`` use), FreeCAD 0.20's ``Area`` and ``Volume`` (its own OCCT
    7.6.3), against the exact values integrated from the lattice directly."""
    from ffd2step.occ_impl import area_volume, read_step

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            mesh = load(name)
            if mesh is None:
                continue
            lat0 = identity_lattice(mesh.bounds, (2, 2, 2), (4, 5, 4))
            for label, move in MEASURE_DEFORMATIONS.items():
                lat = Lattice(lat0.degree, lat0.knots, move(lat0.control_points, lat0.box))
                path = Path(tmp) / f"{Path(name).stem}.step"
                c = ffd2step.convert(mesh, lat, patches=patches)
                c.write_step(path, allow_folded=True)
                occ = area_volume(read_step(path))
                area, volume = c.exact_area_volume()
                fc = freecad_probe(path) or {}
                row = {
                    "mesh": name,
                    "deformation": label,
                    "faces": c.core.face_count,
                    "folded": c.folded,
                    "exact": [area, volume],
                    "occt": list(occ),
                    "freecad": [fc.get("area"), fc.get("volume")],
                }
                errs = [abs(g - e) / abs(e) for g, e in zip(occ + tuple(row["freecad"]), (area, volume) * 2) if g]
                row["worst_rel"] = max(errs)
                rows.append(row)
                print(f"measures {name} {label}: worst {row['worst_rel']:.1e}", file=sys.stderr)
    return rows


STAGES = ("core", "brep", "step_write", "reload", "checks")


def convert_case(mesh, lat, path: Path, samples: int = 3000, **kw) -> tuple[dict, object]:
    """One verified conversion: counts, STEP bytes, ms per face by stage, and the
    deviation from the exact deformation by the one sampling procedure
    (:meth:`Conversion.deviation`: the method's image of sampled mesh points against
    the lattice evaluated there directly)."""
    t0 = time.perf_counter()
    c = ffd2step.convert(mesh, lat, **kw)
    rep = c.write_step(path, samples=2000)
    total = time.perf_counter() - t0
    assert rep.passed, rep.failures
    st = c.statistics()
    faces = st["faces"]
    row = {
        "faces": faces,
        "sub_polygons": st["sub_polygons"],
        "patches": st["patches"],
        "control_points": st["control_points"],
        "edges": st["edges"],
        "step_bytes": path.stat().st_size,
        "ms_per_face": {**{k: c.timings[k] / faces * 1e3 for k in STAGES}, "total": total / faces * 1e3},
        "total_s": total,
        "deviation_rel": c.deviation(samples) / mesh.diagonal,
    }
    return row, c


def bench_patches(cases, freecad: bool = True) -> list[dict]:
    """The region mode (one B-spline face per planar region and slab) against
    the paper's per-box mode, side by side on the same lattice."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, counts in cases:
            mesh = load(name)
            if mesh is None:
                continue
            lat = deformed(mesh, counts)
            row = {"mesh": name, "points": list(counts), "triangles": mesh.polygon_count}
            for mode in ("region", "box"):
                path = Path(tmp) / f"{mode}.step"
                r, c = convert_case(mesh, lat, path, patches=mode)
                r["planar_regions"] = int(len(np.unique(c.core.faces.groups.region)))
                if freecad:
                    got = freecad_probe(path)
                    r["freecad_read_s"] = None if not got or "read_s" not in got else got["read_s"]
                row[mode] = r
            row["face_ratio"] = row["box"]["faces"] / row["region"]["faces"]
            row["bytes_ratio"] = row["box"]["step_bytes"] / row["region"]["step_bytes"]
            rows.append(row)
            print(
                f"patches {name} {counts}: faces x{row['face_ratio']:.2f}, bytes x{row['bytes_ratio']:.2f}",
                file=sys.stderr,
            )
    return rows


#: The lattices of the paper's Table 2: (degree, control points).
TABLE2 = [
    ((2, 2, 2), (4, 4, 4)),
    ((2, 2, 2), (6, 8, 6)),
    ((2, 2, 2), (6, 9, 3)),
    ((2, 2, 2), (6, 5, 6)),
    ((2, 2, 2), (7, 3, 6)),
    ((2, 2, 1), (4, 4, 2)),
    ((2, 2, 1), (5, 5, 2)),
]


#: Meshes up to this many polygons also get their uniform level-1 result written
#: and verified as STEP; above it its size is the vertex method's bytes per face.
UNIFORM_STEP_MAX = 6000


def general_plane_share(mesh) -> float:
    """The share of a mesh's planar regions whose normal has no zero component: the
    planes where skew frames can lower the degree (axis-parallel ones are Table 1's
    special rows, the same in both frames). A mesh is "curved" when most are general."""
    from ffd2step import regions as regions_mod
    from ffd2step.frames import clean_normals

    regions = regions_mod.coplanar_regions(mesh.vertices, mesh.indices, mesh.offsets, mesh.component, mesh.diagonal)
    return float(np.mean(np.all(clean_normals(regions.normal) != 0, axis=1)))


def bench_methods(names, configs=TABLE2, levels=(1, 2, 3)) -> list[dict]:
    """The exact method against vertex-only FFD and uniform subdivision, on
    the paper's Table 2 lattices. Deviations by one procedure for every method.

    The uniform baseline is converted at level 1 where the mesh is small (its STEP
    bytes per face measured; elsewhere those of the vertex method, the same kind of
    face); its deviation at every level comes from the same sampling without a B-rep,
    and the size it needs to match the exact method is extrapolated at its measured
    rate of error decrease per level, with faces x4 per level."""
    from ffd2step.baselines import vertex_deform

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            mesh = load(name)
            if mesh is None:
                continue
            for degree, counts in configs:
                lat = deformed(mesh, counts, degree)
                row = {"mesh": name, "degree": list(degree), "points": list(counts), "triangles": mesh.polygon_count}
                row["general_plane_share"] = general_plane_share(mesh)
                row["exact"], _ = convert_case(mesh, lat, Path(tmp) / "e.step")
                box_skew = core.deform(mesh, lat, "skew", "box")
                box_paper = core.deform(mesh, lat, "paper", "box")
                row["box_sub_polygons"] = box_skew.cut.count
                row["box_patches"] = box_skew.surfaces.count
                row["cp_skew"] = box_skew.surfaces.control_point_count()
                row["cp_paper"] = box_paper.surfaces.control_point_count()
                row["vertex"], _ = convert_case(mesh, lat, Path(tmp) / "v.step", method="vertex")
                if mesh.polygon_count <= UNIFORM_STEP_MAX:
                    uni, _ = convert_case(mesh, lat, Path(tmp) / "u.step", method="uniform", levels=1)
                else:  # the same faces as vertex FFD's, four times as many: its bytes per face
                    v = row["vertex"]
                    uni = {"faces": 4 * v["faces"], "step_bytes": None, "step_bytes_per_face": None}
                measured = uni if uni["step_bytes"] else row["vertex"]
                per_face = measured["step_bytes"] / measured["faces"]
                dev = {}
                for lv in levels:
                    r = vertex_deform(mesh, lat, lv)
                    smp = sampling.sample_mesh(r, 3000, seed=0)
                    dev[lv] = float(sampling.patch_deviation(r, smp).max()) / mesh.diagonal
                uni["deviation_rel"] = dev[1]
                rate = (dev[levels[0]] / dev[levels[-1]]) ** (1 / (levels[-1] - levels[0]))

                def level_for(target, dev=dev, rate=rate):
                    return levels[-1] + max(0.0, np.log(dev[levels[-1]] / target) / np.log(rate))

                need = level_for(max(row["exact"]["deviation_rel"], 1e-16))
                need_tol = level_for(1e-7)  # the read-back check's tolerance
                row["uniform"] = {
                    **uni,
                    "deviation_by_level": {str(k): v for k, v in dev.items()},
                    "rate_per_level": rate,
                    "levels_to_match_exact": need,
                    "bytes_to_match_exact": per_face * uni["faces"] / 4 * 4.0**need,
                    "levels_to_1e-7": need_tol,
                    "bytes_to_1e-7": per_face * uni["faces"] / 4 * 4.0**need_tol,
                }
                row["uniform_size_ratio"] = row["uniform"]["bytes_to_match_exact"] / row["exact"]["step_bytes"]
                row["uniform_size_ratio_1e-7"] = row["uniform"]["bytes_to_1e-7"] / row["exact"]["step_bytes"]
                rows.append(row)
                print(
                    f"methods {name} {degree} {counts}: exact dev {row['exact']['deviation_rel']:.1e}, "
                    f"vertex {row['vertex']['deviation_rel']:.1e}, cp skew/paper {row['cp_skew'] / row['cp_paper']:.2f}",
                    file=sys.stderr,
                )
    return rows


def section(title: str, intro: str) -> list[str]:
    """A second-level heading and its introductory paragraph."""
    return ["", f"## {title}", "", intro, ""]


def table(columns: str, rows: list[list]) -> list[str]:
    """A Markdown table: ``columns`` is "name|name|..." with a trailing ">" on the
    names of right-aligned (numeric) columns; rows are lists of cells."""
    names = columns.split("|")
    head = "| " + " | ".join(n.rstrip(">") for n in names) + " |"
    rule = "|" + "|".join("---:" if n.endswith(">") else "---" for n in names) + "|"
    return [head, rule] + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]


def points(r) -> str:
    return "x".join(map(str, r["points"]))


def stage_cells(t: dict) -> list[str]:
    return [f"{t[k]:.3f}" for k in (*STAGES, "total") if k in t]


def markdown(data) -> str:
    out = [
        "# Benchmarks",
        "",
        f"Recorded by `python scripts/bench.py` on {data['machine']}; medians of {data['repeat']} runs where "
        "repeated. Lattice unless said otherwise: degree 2x2x2, 6x6x6 control points, twisted 30 degrees about z "
        "plus noise 0.01; the exact method in its default region mode.",
        "",
        "Measured: "
        + ", ".join(f"{k} {v}" for k, v in data.get("measured", {}).items())
        + (f" (others {data['date']} or earlier)" if len(data.get("measured", {})) < len(SECTIONS) else ""),
    ]
    if data.get("core"):
        out += section(
            "Core throughput",
            "Cutting + grouping + interpolation in the paper's per-box mode, in sub-polygons per second (goal: "
            "100,000; the paper: ~2,100 in 2002); the region mode's core on the same lattice next to it.",
        )
        out += table(
            "mesh|polygons>|sub-polygons>|patches>|cutting s>|grouping s>|interpolation s>|core s>|sub-polygons/s>"
            "|region core s>|region faces>",
            [
                [r["mesh"], r["polygons"], r["sub_polygons"], r["patches"], f"{r['cutting_s']:.3f}",
                 f"{r['grouping_s']:.3f}", f"{r['interpolation_s']:.3f}", f"{r['core_s']:.3f}",
                 f"{r['sub_polygons_per_s']:,.0f}", f"{r.get('region_core_s', float('nan')):.3f}",
                 r.get("region_faces", "-")]
                for r in data["core"]
            ],
        )  # fmt: skip
    if data.get("conversion"):
        out += section(
            "Conversion cost per face",
            "Milliseconds per output face by stage; `OCCT w+r` is Open CASCADE's own STEP write + read of the same "
            "shape in the same run (each until its writer or reader is released, as in the conversion); `ratio` is "
            "the whole conversion (reload and checks included) over that, the median of the runs' ratios. The bunny "
            "rows are connected patches grown from its first triangle.",
        )
        out += table(
            "mesh|triangles>|faces>|core>|brep>|STEP write>|reload>|checks>|total>|OCCT w+r>|ratio>|STEP MB>"
            "|max dev / diag>",
            [
                [r["mesh"], r["triangles"], r["faces"], *stage_cells(r["ms_per_face"]),
                 f"{r['occ_write_read_ms_per_face']:.3f}", f"{r['ratio_total_to_occ']:.2f}",
                 f"{r['step_bytes'] / 1e6:.1f}", f"{r['max_deviation_rel']:.1e}"]
                for r in data["conversion"]
            ],
        )  # fmt: skip
        conv = {r["mesh"]: r for r in data["conversion"]}
        bunny = sorted((r for k, r in conv.items() if k.startswith("bunny[:")), key=lambda r: r["triangles"])
        if len(bunny) > 1:
            per_face = [r["ms_per_face"]["total"] for r in bunny]
            out += [
                "",
                f"Time per face on stanford-bunny from {bunny[0]['triangles']:,} to {bunny[-1]['triangles']:,} "
                f"triangles: the largest over the smallest **{max(per_face) / min(per_face):.2f}x** (goal: within 1.5x).",
            ]
    if data.get("large"):
        out += section(
            "Large meshes end to end",
            "`ffd2step convert MESH --points 6 6 6 --twist z:30 --noise 0.01:1`, verification included, one process each.",
        )
        out += table(
            "mesh|triangles>|faces>|exit>|wall s>|ms/face>|peak RSS MB>|STEP MB>|verified",
            [
                [r["mesh"], r["triangles"], r["faces"], r["rc"], f"{r['wall_s']:.1f}", f"{r['ms_per_face']:.2f}",
                 f"{r['peak_rss_mb']:.0f}", f"{r['step_mb']:.0f}", r["verified"]]
                for r in data["large"]
            ],
        )  # fmt: skip
    if data.get("freecad"):
        out += section(
            "FreeCAD 0.20 reading the files",
            "`Part.read` in `freecadcmd` (FreeCAD's own OCCT 7.6.3), same lattice as above (`check(True)` not timed).",
        )
        out += table(
            "mesh|faces>|Part.read s>|ms/face>|solids>|isValid",
            [
                [r["mesh"], r["faces"], f"{r['read_s']:.1f}", f"{r['ms_per_face']:.2f}", r["solids"], r["valid"]]
                for r in data["freecad"]
            ],
        )
    if data.get("measures"):
        out += section(
            "Area and volume as consumers measure them",
            "Default `convert` files (region mode) under strong deformations of a degree 2x2x2, 4x5x4 lattice. "
            "OCCT: its default `BRepGProp` integration of the file read back (CadQuery's `Volume()`, build123d's "
            "`volume`); FreeCAD: `Shape.Area` and `Shape.Volume` in FreeCAD 0.20 (OCCT 7.6.3); exact: integrated "
            "from the lattice directly (`Conversion.exact_area_volume`). Relative errors.",
        )
        rows = []
        for r in data["measures"]:
            (ea, ev), (oa, ov), (fa, fv) = r["exact"], r["occt"], r["freecad"]

            def rel(got, want):
                return "-" if got is None else f"{abs(got - want) / abs(want):.1e}"

            rows.append(
                [Path(r["mesh"]).stem, r["deformation"], r["faces"], f"{ev:.9g}", rel(ov, ev), rel(fv, ev),
                 f"{ea:.9g}", rel(oa, ea), rel(fa, ea)]
            )  # fmt: skip
        out += table("mesh|deformation|faces>|exact volume>|OCCT>|FreeCAD>|exact area>|OCCT>|FreeCAD>", rows)
        worst = max(r["worst_rel"] for r in data["measures"])
        out += ["", f"Worst relative error over every row and consumer: **{worst:.1e}** (goal: 1e-9)."]
    if data.get("patches"):
        out += section(
            "Patch modes: one face per planar region against one patch per knot box",
            "The same lattice (degree 2x2x2, twist 30 + noise 0.01) through `--patches region` (default) and "
            "`--patches box` (the paper's). `regions` is the number of planar regions of the mesh: no mode "
            "that keeps a face planar-region-wise can have fewer faces. Times in ms per output face; FreeCAD is "
            "`Part.read` in `freecadcmd`.",
        )
        rows = []
        for r in data["patches"]:
            for mode in ("region", "box"):
                m = r[mode]
                fc = m.get("freecad_read_s")
                rows.append(
                    [r["mesh"], points(r), m["planar_regions"], mode, m["faces"], m["control_points"],
                     f"{m['step_bytes'] / 1e6:.2f}", *stage_cells(m["ms_per_face"]), f"{m['total_s']:.1f}",
                     "-" if fc is None else f"{fc:.1f}", f"{m['deviation_rel']:.1e}"]
                )  # fmt: skip
        out += table(
            "mesh|points|regions>|mode|faces>|control points>|STEP MB>|core>|brep>|write>|reload>|checks>"
            "|total ms>|total s>|FreeCAD read s>|max dev / diag>",
            rows,
        )
        out += [""] + table(
            "mesh|points|faces box / region>|STEP bytes box / region>",
            [[r["mesh"], points(r), f"{r['face_ratio']:.2f}", f"{r['bytes_ratio']:.2f}"] for r in data["patches"]],
        )
    if data.get("methods"):
        out += methods_markdown(data["methods"])
    return "\n".join(out) + "\n"


def methods_markdown(methods: list[dict]) -> list[str]:
    out = section(
        "Exact against the baselines, on the paper's Table 2 lattices",
        "Each lattice is the identity over the mesh's box, twisted 30 degrees about z plus noise 0.01. "
        "`sub-polygons` and `patches` are the paper's (per knot box); `faces` is the default region "
        "mode's output. Control points per knot box with skew and with the paper's frames. Deviation: the "
        "largest distance, over 3000 points sampled on the mesh, between a method's image of the point and "
        "the lattice evaluated there directly, relative to the diagonal (one procedure for all). "
        f"Uniform: converted and verified at level 1 up to {UNIFORM_STEP_MAX} polygons (`-` above: its bytes per "
        "face are then the vertex method's, the same kind of face); `L*` is the level its measured error rate "
        "needs to match the exact method's deviation and `STEP at L*` the size that would take (faces x4 per "
        "level at its measured bytes per face); the same for 1e-7 of the diagonal, the read-back check's tolerance.",
    )
    rows = []
    for r in methods:
        e, v, u = r["exact"], r["vertex"], r["uniform"]
        d = u["deviation_by_level"]
        rows.append(
            [r["mesh"], "x".join(map(str, r["degree"])), points(r), r["triangles"], r["box_sub_polygons"],
             r["box_patches"], e["faces"], r["cp_skew"], r["cp_paper"], f"{r['cp_skew'] / r['cp_paper']:.3f}",
             f"{e['step_bytes'] / 1e6:.2f}", f"{e['ms_per_face']['total']:.2f}", f"{e['deviation_rel']:.1e}",
             f"{v['step_bytes'] / 1e6:.2f}", f"{v['deviation_rel']:.1e}",
             "-" if u["step_bytes"] is None else f"{u['step_bytes'] / 1e6:.2f}",
             f"{d['1']:.1e} / {d['2']:.1e} / {d['3']:.1e}", f"{u['levels_to_match_exact']:.1f}",
             f"{r['uniform_size_ratio']:.1e}", f"{u['levels_to_1e-7']:.1f}", f"{r['uniform_size_ratio_1e-7']:.1e}"]
        )  # fmt: skip
    out += table(
        "mesh|degree|points|triangles>|sub-polygons>|patches>|faces>|cp skew>|cp paper>|skew/paper>"
        "|exact STEP MB>|exact ms/face>|exact dev>|vertex STEP MB>|vertex dev>|uniform L1 STEP MB>"
        "|uniform dev L1/L2/L3|L*>|STEP at L* / exact>|L at 1e-7>|STEP at 1e-7 / exact>",
        rows,
    )
    out += ["", "Time per stage, ms per output face, degree 2x2x2 with 6x8x6 points (`uniform` where converted):", ""]
    rows = [
        [r["mesh"], method, r[method]["faces"], *stage_cells(r[method]["ms_per_face"])]
        for r in methods
        if r["points"] == [6, 8, 6]
        for method in ("exact", "vertex", "uniform")
        if "ms_per_face" in r[method]
    ]
    out += table("mesh|method|faces>|core>|brep>|STEP write>|reload>|checks>|total>", rows)
    worst = max(r["exact"]["deviation_rel"] for r in methods)
    curved = [r for r in methods if r["degree"] == [2, 2, 2] and r["general_plane_share"] > 0.5]
    skew = max((r["cp_skew"] / r["cp_paper"] for r in curved), default=float("nan"))
    size = min(r["uniform_size_ratio"] for r in methods)
    size7 = min(r["uniform_size_ratio_1e-7"] for r in methods)
    out += [
        "",
        f"Goals: exact deviation at most 1e-9 of the diagonal on every case: worst **{worst:.1e}**. "
        f"Skew frames against the paper's, degree 2x2x2 on curved meshes (most planes general, not "
        f"axis-parallel: {', '.join(sorted({r['mesh'] for r in curved}))}): at most **{skew:.3f}** of the "
        f"control points (goal: 0.75 or less). Uniform subdivision at the exact method's deviation: at least "
        f"**{size:.1e}x** the exact STEP (goal: 100x); even at 1e-7 of the diagonal at least **{size7:.1e}x**.",
    ]
    return out


README_MESHES = ("samples/bracket.obj", "fandisk", "rocker-arm", "cow")


def readme_summary(data) -> str:
    """The README's summary table: exact against the baselines at degree 2x2x2, 6x8x6."""
    rows = [r for r in data.get("methods", []) if r["points"] == [6, 8, 6] and r["mesh"] in README_MESHES]
    if not rows:
        return ""
    out = [
        "| mesh (triangles) | method | faces | STEP MB | max deviation / diagonal |",
        "|---|---|---:|---:|---:|",
    ]
    for r in sorted(rows, key=lambda r: README_MESHES.index(r["mesh"])):
        e, v, u = r["exact"], r["vertex"], r["uniform"]
        name = f"{Path(r['mesh']).stem} ({r['triangles']})"
        out.append(f"| {name} | **exact** | {e['faces']} | {e['step_bytes'] / 1e6:.2f} | {e['deviation_rel']:.0e} |")
        out.append(f"| | vertex FFD | {v['faces']} | {v['step_bytes'] / 1e6:.2f} | {v['deviation_rel']:.0e} |")
        mb = "-" if u["step_bytes"] is None else f"{u['step_bytes'] / 1e6:.2f}"
        out.append(f"| | uniform, 1 level | {u['faces']} | {mb} | {u['deviation_rel']:.0e} |")
        faces7 = u["faces"] / 4 * 4.0 ** u["levels_to_1e-7"]
        out.append(
            f"| | uniform, {u['levels_to_1e-7']:.1f} levels (extrapolated) | {faces7:.1e} | "
            f"{u['bytes_to_1e-7'] / 1e6:.1e} | 1e-07 |"
        )
    out.append("")
    out.append(
        "Lattice: degree 2×2×2, 6×8×6 control points (a configuration of the paper's Table 2), twisted 30° plus noise."
    )
    return "\n".join(out)


def update_readme(data) -> None:
    path = ROOT / "README.md"
    text = path.read_text()
    start, end = "<!-- bench:summary -->", "<!-- /bench:summary -->"
    table = readme_summary(data)
    if start in text and end in text and table:
        head, rest = text.split(start, 1)
        _, tail = rest.split(end, 1)
        path.write_text(f"{head}{start}\n{table}\n{end}{tail}")


SECTIONS = ("core", "conversion", "patches", "methods", "large", "freecad", "measures")
PATCH_CASES = [(m, c) for m in ("fandisk", "rocker-arm") for c in ((6, 6, 6), (6, 8, 6))] + [
    ("samples/bracket.obj", (6, 6, 6))
]
#: the samples and the public meshes (beetle-alt and stanford-bunny: see "large")
METHOD_MESHES = [
    "samples/cube.stl",
    "samples/bracket.obj",
    "samples/sphere.stl",
    "fandisk",
    "rocker-arm",
    "cow",
    "homer",
    "spot",
    "teapot",
    "suzanne",
    "beetle",
    "woody",
]


def run_section(name: str, quick: bool, repeat: int) -> list[dict]:
    if name == "core":
        names = ["samples/sphere.stl", "cow", "fandisk", "rocker-arm"]
        return bench_core(names + ([] if quick else ["beetle-alt", "stanford-bunny"]), repeat)
    if name == "conversion":
        cases = [(n, load(n)) for n in (["cow", "fandisk"] if quick else ["cow", "fandisk", "rocker-arm"])]
        bunny = load("stanford-bunny")
        if bunny is not None:
            sizes = [1000, 5000] if quick else [1000, 5000, 20000, bunny.polygon_count]
            cases += [(f"bunny[:{n}]", subset(bunny, n) if n < bunny.polygon_count else bunny) for n in sizes]
        return bench_conversion([(a, m) for a, m in cases if m is not None], 2 if quick else 3)
    if name == "patches":
        return bench_patches(PATCH_CASES[:1] + PATCH_CASES[-1:] if quick else PATCH_CASES)
    if name == "methods":
        return bench_methods(METHOD_MESHES[:4] if quick else METHOD_MESHES, TABLE2[:2] if quick else TABLE2)
    if name == "large":
        return [] if quick else bench_large(["beetle-alt", "stanford-bunny"])
    if name == "freecad":
        return bench_freecad(["cow"] if quick else ["cow", "fandisk", "homer", "rocker-arm"])
    if name == "measures":
        return bench_measures(MEASURE_MESHES[:2] if quick else MEASURE_MESHES)
    raise SystemExit(f"unknown section {name!r}; choose from {', '.join(SECTIONS)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeat", type=int, default=None)
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    ap.add_argument(
        "--sections",
        default=",".join(SECTIONS),
        help=f"comma-separated sections to run ({', '.join(SECTIONS)}); others are kept from the existing JSON",
    )
    ap.add_argument("--render", action="store_true", help="only rewrite the Markdown and README from the JSON")
    ap.add_argument(
        "--readme-rows",
        action="store_true",
        help="re-measure only the README summary's rows (methods on its meshes at 6x8x6), keeping the others",
    )
    args = ap.parse_args()
    out = Path(args.out)
    repeat = args.repeat or (3 if args.quick else 5)
    old = out.with_suffix(".json")
    data = json.loads(old.read_text()) if old.exists() else {}
    if args.render:
        out.write_text(markdown(data))
        update_readme(data)
        print(out)
        return
    if args.readme_rows:
        fresh = bench_methods(README_MESHES, [((2, 2, 2), (6, 8, 6))])
        keys = {(r["mesh"], tuple(r["points"])) for r in fresh}
        data["methods"] = [r for r in data.get("methods", []) if (r["mesh"], tuple(r["points"])) not in keys] + fresh
        data.setdefault("measured", {})["methods"] = (
            f"{data['measured'].get('methods', '')}; README rows {time.strftime('%Y-%m-%d')}"
        )
        out.write_text(markdown(data))
        out.with_suffix(".json").write_text(json.dumps(data, indent=1) + "\n")
        update_readme(data)
        print(out)
        return
    data.update(
        {
            "quick": args.quick,
            "repeat": repeat,
            "machine": f"{platform.machine()} {platform.python_implementation()} {platform.python_version()}",
            "date": time.strftime("%Y-%m-%d"),
        }
    )
    for name in args.sections.split(","):
        data[name] = run_section(name.strip(), args.quick, repeat)
        data.setdefault("measured", {})[name] = f"{time.strftime('%Y-%m-%d')}{' --quick' if args.quick else ''}"
        out.parent.mkdir(exist_ok=True)
        out.write_text(markdown(data))
        out.with_suffix(".json").write_text(json.dumps(data, indent=1) + "\n")
    if not args.quick:
        update_readme(data)
    print(out)


if __name__ == "__main__":
    main()
