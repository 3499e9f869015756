"""Benchmarks (issues 2 and 3): core throughput and the cost of a conversion per face.

Writes docs/benchmarks.md and docs/benchmarks.json. Figures are medians over
--repeat runs, measured here and now; ratios are taken side by side in one run.

  python scripts/bench.py            # everything (about 15 minutes on 2 cores)
  python scripts/bench.py --quick    # smaller meshes, fewer repeats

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

import ffd2step  # noqa: E402
from ffd2step import core  # noqa: E402
from ffd2step.deform import noise, twist  # noqa: E402
from ffd2step.lattice import Lattice, identity_lattice  # noqa: E402
from ffd2step.mesh import clean  # noqa: E402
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
    """The first ``count`` polygons of a mesh (an open patch), for size scaling on one geometry."""
    m = mesh.offsets[count]
    return clean(mesh.vertices, mesh.indices[:m], mesh.offsets[: count + 1], where="subset")


def bench_core(names, repeat) -> list[dict]:
    rows = []
    for name in names:
        mesh = load(name)
        if mesh is None:
            continue
        lat = deformed(mesh)
        times, stages = [], []
        for _ in range(repeat):
            t = time.perf_counter()
            r = core.deform(mesh, lat)
            times.append(time.perf_counter() - t)
            stages.append(r.timings)
        med = statistics.median(times)
        rows.append(
            {
                "mesh": name,
                "polygons": mesh.polygon_count,
                "sub_polygons": r.cut.count,
                "patches": r.groups.count,
                "core_s": med,
                "cutting_s": statistics.median(s["cutting"] for s in stages),
                "grouping_s": statistics.median(s["grouping"] for s in stages),
                "interpolation_s": statistics.median(s["interpolation"] for s in stages),
                "sub_polygons_per_s": r.cut.count / med,
            }
        )
        print(f"core {name}: {rows[-1]['sub_polygons_per_s']:.0f} sub-polygons/s", file=sys.stderr)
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
    """Issue 7: large meshes end to end through the command line, each in its own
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


def bench_freecad(names) -> list[dict]:
    """Issue 5: what opening our files costs a FreeCAD user (Part.read, FreeCAD's own OCCT)."""
    import os
    import shutil
    import subprocess

    exe = shutil.which("freecadcmd")
    if exe is None:
        return []
    rows = []
    probe = ROOT / "scripts" / "freecad_probe.py"
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            mesh = load(name)
            if mesh is None:
                continue
            path = Path(tmp) / f"{name}.step"
            c = ffd2step.convert(mesh, deformed(mesh))
            c.write_step(path)
            env = {**os.environ, "FFD2STEP_PROBE": str(path), "FFD2STEP_PROBE_CHECK": "0"}
            proc = subprocess.run([exe, str(probe)], env=env, capture_output=True, text=True)
            got = json.loads(
                [ln for ln in proc.stdout.splitlines() if ln.startswith("FFD2STEP-PROBE ")][-1].split(" ", 1)[1]
            )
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


def markdown(data) -> str:
    out = [
        "# Benchmarks",
        "",
        f"Recorded by `python scripts/bench.py{' --quick' if data['quick'] else ''}` "
        f"on {data['machine']}, {data['date']}; medians of {data['repeat']} runs. Lattice: degree 2x2x2, "
        "6x6x6 control points, twisted 30 degrees about z plus noise 0.01.",
        "",
    ]
    out += [
        "## Core throughput (issue 2)",
        "",
        "Cutting + grouping + interpolation, in sub-polygons per second (goal: 100,000; the paper: ~2,100 in 2002).",
        "",
        "| mesh | polygons | sub-polygons | patches | cutting s | grouping s | interpolation s | core s | sub-polygons/s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in data["core"]:
        out.append(
            f"| {r['mesh']} | {r['polygons']} | {r['sub_polygons']} | {r['patches']} | {r['cutting_s']:.3f} | "
            f"{r['grouping_s']:.3f} | {r['interpolation_s']:.3f} | {r['core_s']:.3f} | {r['sub_polygons_per_s']:,.0f} |"
        )
    out += [
        "",
        "## Conversion cost per face (issue 3)",
        "",
        "Milliseconds per output face by stage; `OCCT w+r` is Open CASCADE's own STEP write + read of the same shape "
        "in the same run; `ratio` is the whole conversion (reload and checks included) over that.",
        "",
        "| mesh | triangles | faces | core | brep | STEP write | reload | checks | total | OCCT w+r | ratio | STEP MB | max dev / diag |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in data["conversion"]:
        s = r["ms_per_face"]
        out.append(
            f"| {r['mesh']} | {r['triangles']} | {r['faces']} | {s['core']:.3f} | {s['brep']:.3f} | {s['step_write']:.3f} | "
            f"{s['reload']:.3f} | {s['checks']:.3f} | {s['total']:.3f} | {r['occ_write_read_ms_per_face']:.3f} | "
            f"{r['ratio_total_to_occ']:.2f} | {r['step_bytes'] / 1e6:.1f} | {r['max_deviation_rel']:.1e} |"
        )
    if data.get("large"):
        out += [
            "",
            "## Large meshes end to end (issue 7)",
            "",
            "`ffd2step convert MESH --points 6 6 6 --twist z:30 --noise 0.01:1`, verification included, one process each.",
            "",
            "| mesh | triangles | faces | exit | wall s | ms/face | peak RSS MB | STEP MB | verified |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---|",
        ]
        for r in data["large"]:
            out.append(
                f"| {r['mesh']} | {r['triangles']} | {r['faces']} | {r['rc']} | {r['wall_s']:.1f} | {r['ms_per_face']:.2f} | "
                f"{r['peak_rss_mb']:.0f} | {r['step_mb']:.0f} | {r['verified']} |"
            )
    if data.get("freecad"):
        out += [
            "",
            "## FreeCAD 0.20 reading the files (issue 5)",
            "",
            "`Part.read` in `freecadcmd` (FreeCAD's own OCCT 7.6.3), same lattice as above; `check(True)` is not timed "
            "here (it costs about 19 ms per face: 164 s for fandisk).",
            "",
            "| mesh | faces | Part.read s | ms/face | solids | isValid |",
            "|---|---:|---:|---:|---:|---|",
        ]
        for r in data["freecad"]:
            out.append(
                f"| {r['mesh']} | {r['faces']} | {r['read_s']:.1f} | {r['ms_per_face']:.2f} | {r['solids']} | {r['valid']} |"
            )
    conv = {r["mesh"]: r for r in data["conversion"]}
    small, big = (
        conv.get("bunny[:5000]"),
        next((r for k, r in conv.items() if k.startswith("bunny[:") and r["triangles"] > 60000), None),
    )
    if small and big:
        ratio = big["ms_per_face"]["total"] / small["ms_per_face"]["total"]
        out += [
            "",
            f"Time per face, stanford-bunny at {big['triangles']} triangles against 5,000: **{ratio:.2f}x** (goal: within 1.5x).",
        ]
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeat", type=int, default=None)
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    ap.add_argument("--large-only", action="store_true", help="redo only the large-mesh section of an existing JSON")
    ap.add_argument("--freecad-only", action="store_true", help="redo only the FreeCAD section of an existing JSON")
    args = ap.parse_args()
    out = Path(args.out)
    if args.large_only or args.freecad_only:
        data = json.loads(out.with_suffix(".json").read_text())
        if args.large_only:
            data["large"] = bench_large(["beetle-alt", "stanford-bunny"])
        if args.freecad_only:
            data["freecad"] = bench_freecad(["cow", "fandisk"])
        out.write_text(markdown(data))
        out.with_suffix(".json").write_text(json.dumps(data, indent=1) + "\n")
        print(out)
        return
    repeat = args.repeat or (3 if args.quick else 5)
    core_names = ["samples/sphere.stl", "cow", "fandisk", "rocker-arm"] + (
        [] if args.quick else ["beetle-alt", "stanford-bunny"]
    )
    data = {
        "quick": args.quick,
        "repeat": repeat,
        "machine": f"{platform.machine()} {platform.python_implementation()} {platform.python_version()}",
        "date": time.strftime("%Y-%m-%d"),
    }
    data["core"] = bench_core(core_names, repeat)
    conv_repeat = 2 if args.quick else 3
    cases = [(n, load(n)) for n in (["cow", "fandisk"] if args.quick else ["cow", "fandisk", "rocker-arm"])]
    bunny = load("stanford-bunny")
    if bunny is not None:
        sizes = [1000, 5000] if args.quick else [1000, 5000, 20000, bunny.polygon_count]
        cases += [(f"bunny[:{n}]", subset(bunny, n) if n < bunny.polygon_count else bunny) for n in sizes]
    data["conversion"] = bench_conversion([(a, m) for a, m in cases if m is not None], conv_repeat)
    data["large"] = [] if args.quick else bench_large(["beetle-alt", "stanford-bunny"])
    data["freecad"] = bench_freecad(["cow"] if args.quick else ["cow", "fandisk"])
    out.parent.mkdir(exist_ok=True)
    out.write_text(markdown(data))
    out.with_suffix(".json").write_text(json.dumps(data, indent=1) + "\n")
    print(out)


if __name__ == "__main__":
    main()
