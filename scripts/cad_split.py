"""CAD parts whose faces knot planes cross (docs/design.md, "CAD parts"): per STEP
part, what ``ffd2step convert PART.step -o OUT.step --points 4 4 4 --twist z:30
--bend x:20`` does (a 4x4x4 degree-2 lattice over the part's box), through the same
``convert_part``: the input's faces and the file's, the faces split per surface type
and the pieces they became, the new edges on the knot planes with their largest
tolerance, the checks of the file read back (valid, free edges, solids, the largest
distance of the input's mapped points to its faces) and the seconds.

    python scripts/cad_split.py [PART.step ...] [--points 4 4 4] [--json FILE]

Without parts: every STEP file of ../shared/parts/voron-0/step.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from ffd2step.app.cad_conversion import convert_part
from ffd2step.settings import Settings

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "parts" / "voron-0" / "step"
EDITS = (("twist", "z:30"), ("bend", "x:20"))


def run(path: Path, out: Path, points: tuple[int, int, int]) -> dict:
    """One part's row (see the module docstring)."""
    start = time.perf_counter()
    settings = Settings(points=points, shaped=("points",), deformations=EDITS)
    conversion = convert_part(path, settings=settings)
    check = conversion.write_step(out / path.name)
    stats = conversion.statistics()
    return {
        "part": path.name,
        "faces_in": stats["input"]["faces"],
        "faces_out": sum(check.faces.values()),
        "split": {k: [row["split"], row["pieces"]] for k, row in stats["faces_by_type"].items() if row["split"]},
        "split_faces": stats["split"]["faces"],
        "section_edges": stats["split"]["section_edges"],
        "lowered": stats["split"]["lowered"],
        "split_s": stats["split"]["seconds"],
        "valid": check.valid,
        "free_edges": check.file.free_edges,
        "solids": [check.file.solids, check.input.solids],
        "max_deviation_rel": check.max_deviation / check.diagonal,
        "points": check.points,
        "max_degree": stats["max_degree"],
        "seconds": time.perf_counter() - start,
        "timings_s": stats["timings_s"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("parts", nargs="*", type=Path)
    ap.add_argument("--points", nargs=3, type=int, default=(4, 4, 4))
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    parts = args.parts or sorted(SHARED.glob("*.step"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in parts:
            try:
                row = run(path, Path(tmp), tuple(args.points))
            except Exception as exc:  # a row per part, failures included
                row = {"part": path.name, "error": f"{type(exc).__name__}: {exc}"}
            rows.append(row)
            print(json.dumps(row), flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return int(any("error" in r or not r["valid"] for r in rows))


if __name__ == "__main__":
    sys.exit(main())
