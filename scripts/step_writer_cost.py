"""What a STEP file costs per face: Open CASCADE's B-rep and writer against the STEP
text writer (docs/design.md, "The STEP writer"), side by side.

Each mesh (default: fandisk and cow, degree 2x2x2, 6x6x6, twist z:30 + noise 0.01, as
``scripts/check_cost.py`` sets it up) is converted once; then, ``--repeat`` times in
turn, its B-rep is built and written by Open CASCADE (``occ_impl.brep.build`` +
``occ_impl.step.write_step``) and its text written from the core's arrays
(``step.text.write_step``), and each file read back by Open CASCADE
(``occ_impl.step.read_step``). Prints the medians in ms per output face, their
ratios, and the files' sizes. With ``--verified``, also a whole verified conversion
(``convert`` + ``Conversion.write_step``, which writes the text and reads it back
and checks it) against Open CASCADE's own write + read of the same shape
(``bench.occt.plain_round_trip``, the yardstick of ``docs/benchmarks.md``), in turn.

Run: python scripts/step_writer_cost.py [--meshes fandisk cow] [--repeat 5] [--verified]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))
MESHES = ROOT.parent / "shared" / "meshes"

from bench.occt import plain_round_trip  # noqa: E402

import ffd2step  # noqa: E402
from ffd2step.app.edits import apply_all, parse  # noqa: E402
from ffd2step.occ_impl import brep, step  # noqa: E402
from ffd2step.step import text  # noqa: E402


def timed(fn, *args):
    """(seconds, what ``fn(*args)`` returns)."""
    t0 = time.perf_counter()
    out = fn(*args)
    return time.perf_counter() - t0, out


def setup(name: str):
    """(the mesh, the lattice): scripts/check_cost.py's."""
    mesh = ffd2step.load(MESHES / f"{name}.obj")
    edits = [parse("twist", "z:30"), parse("noise", "0.01:1")]
    return mesh, apply_all(ffd2step.default_lattice(mesh, (2, 2, 2), (6, 6, 6)), edits)


def verified(name: str, repeat: int, tmp: Path) -> dict:
    """A verified conversion's total and stages against Open CASCADE's write + read of its shape."""
    mesh, lattice = setup(name)
    rows: dict[str, list[float]] = {k: [] for k in ("total", "step_write", "reload", "checks", "occ")}
    for _ in range(repeat):
        t0 = time.perf_counter()
        c = ffd2step.convert(mesh, lattice)
        report = c.write_step(tmp / f"{name}.verified.step")
        rows["total"].append(time.perf_counter() - t0)
        assert report.passed, report.failures
        for k in ("step_write", "reload", "checks"):
            rows[k].append(c.timings[k])
        rows["occ"].append(sum(plain_round_trip(c.shape, tmp / f"{name}.plain.step")))
    faces = c.core.face_count
    out = {
        "mesh": name,
        "faces": faces,
        "ms_per_face": {k: statistics.median(v) / faces * 1e3 for k, v in rows.items()},
        "ratio_total_to_occ": statistics.median(t / o for t, o in zip(rows["total"], rows["occ"])),
    }
    m = out["ms_per_face"]
    print(
        f"{name} verified: total {m['total']:.3f} ms/face (write {m['step_write']:.3f}, reload {m['reload']:.3f}, "
        f"checks {m['checks']:.3f}); OCCT write + read {m['occ']:.3f}; ratio {out['ratio_total_to_occ']:.2f}"
    )
    return out


def measure(name: str, repeat: int, tmp: Path) -> dict:
    mesh, lattice = setup(name)
    core = ffd2step.convert(mesh, lattice).core
    occ_file, text_file = tmp / f"{name}.occ.step", tmp / f"{name}.text.step"
    rows: dict[str, list[float]] = {k: [] for k in ("build", "occ_write", "text_write", "occ_read", "text_read")}
    for _ in range(repeat):  # in turn, so both see the same machine
        seconds, built = timed(brep.build, core)
        rows["build"].append(seconds)
        rows["occ_write"].append(timed(step.write_step, built.shape, occ_file, name)[0])
        rows["text_write"].append(timed(text.write_step, core, text_file, name)[0])
        rows["occ_read"].append(timed(step.read_step, occ_file)[0])
        rows["text_read"].append(timed(step.read_step, text_file)[0])
    faces = core.face_count
    ms = {k: statistics.median(v) / faces * 1e3 for k, v in rows.items()}
    occ = [b + w for b, w in zip(rows["build"], rows["occ_write"])]
    out = {
        "mesh": name,
        "faces": faces,
        "repeat": repeat,
        "ms_per_face": {**ms, "build_and_occ_write": statistics.median(occ) / faces * 1e3},
        "write_ratio": statistics.median(t / o for t, o in zip(rows["text_write"], occ)),
        "read_ratio": statistics.median(t / o for t, o in zip(rows["text_read"], rows["occ_read"])),
        "mb": {"occ": occ_file.stat().st_size / 1e6, "text": text_file.stat().st_size / 1e6},
    }
    m = out["ms_per_face"]
    print(
        f"{name} ({faces} faces): build + OCCT write {m['build_and_occ_write']:.3f} ms/face "
        f"(build {m['build']:.3f}, write {m['occ_write']:.3f}), text write {m['text_write']:.3f} "
        f"(ratio {out['write_ratio']:.2f}); read back: OCCT's file {m['occ_read']:.3f}, "
        f"the text's {m['text_read']:.3f} (ratio {out['read_ratio']:.2f}); "
        f"{out['mb']['occ']:.1f} MB and {out['mb']['text']:.1f} MB"
    )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", nargs="+", default=["fandisk", "cow"])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--verified", action="store_true", help="also time whole verified conversions")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        results = [measure(name, args.repeat, Path(tmp)) for name in args.meshes]
        if args.verified:
            results += [verified(name, args.repeat, Path(tmp)) for name in args.meshes]
    print(json.dumps(results))


if __name__ == "__main__":
    main()
