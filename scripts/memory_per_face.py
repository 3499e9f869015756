"""Peak memory per output face of ``ffd2step convert``: the constants of
``ffd2step/sizes.py`` (``BASE_BYTES``, ``BYTES_PER_PIECE``, ``BYTES_PER_FLAT_FACE``).

Each case is one verified conversion (the read-back is the peak); its peak RSS is
the largest of the command's processes (``ru_maxrss`` of the children, measured in a
process of its own per case), its face count read from the report. Per face: (peak -
the peak of converting the unit cube, which is Python, numpy and Open CASCADE) /
faces; per piece: the same over the pieces ``sizes.pieces_estimate`` counts for it.

    python scripts/memory_per_face.py
    python scripts/memory_per_face.py --cases fandisk:exact bracket:uniform:5
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
LATTICE = ["--points", "6", "8", "6", "--twist", "z:30"]
PROBE = (
    "import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True); "
    "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
)
DEFAULT_CASES = [
    "cow:exact",
    "fandisk:exact",
    "rocker-arm:exact",
    "fandisk:box",
    "fandisk:vertex",
    "rocker-arm:vertex",
    "bracket:uniform:5",
    "cube:uniform:6",
]


def mesh_path(name: str) -> Path:
    for d, suffix in ((ROOT / "samples", ".obj"), (ROOT / "samples", ".stl"), (SHARED, ".obj")):
        if (d / f"{name}{suffix}").exists():
            return d / f"{name}{suffix}"
    raise SystemExit(f"no mesh {name}")


def one(case: str, tmp: Path) -> dict:
    """Peak RSS (bytes) and faces of one conversion, ``MESH:METHOD[:LEVELS]`` (``box``: the exact
    method in box mode)."""
    name, method, *levels = case.split(":")
    out, rep = tmp / f"{name}.step", tmp / f"{name}.json"
    extra = ["--patches", "box"] if method == "box" else ["--method", method]
    if levels:
        extra += ["--levels", levels[0]]
    cmd = [sys.executable, "-m", "ffd2step", "convert", str(mesh_path(name)), "-o", str(out), "--report", str(rep)]
    # a process of its own per case: ru_maxrss of the children is the largest one's so far
    probe = subprocess.run(
        [sys.executable, "-c", PROBE, *cmd, *LATTICE, *extra, "--quiet"], check=True, stdout=subprocess.PIPE
    )
    peak = int(probe.stdout)
    report = json.loads(rep.read_text())
    out.unlink()
    return {"case": case, "faces": report["faces"], "peak": peak * 1024, "pieces": pieces(case)}


def pieces(case: str) -> float:
    """What ``sizes.check_conversion`` counts for the case (this tree's ffd2step)."""
    sys.path.insert(0, str(ROOT))
    import ffd2step
    from ffd2step import sizes
    from ffd2step.app.edits import apply_all, parse

    name, method, *levels = case.split(":")
    mesh = ffd2step.load(mesh_path(name))
    points = tuple(int(n) for n in LATTICE[1:4])
    lattice = apply_all(ffd2step.default_lattice(mesh, (2, 2, 2), points), [parse("twist", LATTICE[-1])])
    base = "exact" if method == "box" else method
    return sizes.check_conversion(
        mesh, lattice, method=base, levels=int(levels[0]) if levels else 0, region=method == "exact"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", default=DEFAULT_CASES, help="MESH:METHOD[:LEVELS]")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        base = one("cube:exact", Path(tmp))["peak"]
        print(f"base (unit cube): peak {base / 2**20:.0f} MiB")
        for case in args.cases:
            r = one(case, Path(tmp))
            above = r["peak"] - base
            print(
                f"{case:20s} faces {r['faces']:7d}  pieces {r['pieces']:9.0f}  peak {r['peak'] / 2**20:7.0f} MiB  "
                f"{above / r['faces'] / 1024:6.1f} KiB/face  {above / r['pieces'] / 1024:6.1f} KiB/piece"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
