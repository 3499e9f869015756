"""CAD parts deformed exactly (docs/design.md, "CAD parts"): per STEP part, under a
3x3x3 Bézier lattice (degree 2, one span per axis) over the part's box, twisted 20
degrees about z plus noise 0.02 of the diagonal (and the identity lattice), the
faces by surface kind, the largest degrees made, the pcurves by how they were made,
the checks of the file read back, its size and the time.

    python scripts/cad_parts.py [PART.step ...] [--out DIR] [--fine 1e-9] [--json FILE]

Without parts: every STEP file of ../shared/parts/voron-0/step.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from ffd2step.app.edits import noise, twist
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.occ_impl.cad import check_part, deform_part, part_bounds, read_part, write_part
from ffd2step.occ_impl.inspection import area_volume
from ffd2step.occ_impl.step import read_step_as, write_step

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "parts" / "voron-0" / "step"


def lattices(shape):
    lat = identity_lattice(part_bounds(shape), (2, 2, 2), (3, 3, 3))
    cp = noise(twist(lat.control_points, lat.box, 2, 20.0), lat.box, 0.02, 0)
    return {"identity": lat, "twist20+noise0.02": Lattice(lat.degree, lat.knots, cp)}


def run(path: Path, out: Path, fine: float | None) -> dict:
    shape = read_part(path)
    row: dict = {"part": path.name}
    ia, iv = area_volume(shape)
    row["input"] = {"area": ia, "volume": iv}
    if fine is not None:
        row["input"]["area_fine"], row["input"]["volume_fine"] = area_volume(shape, fine)
        # the input itself through a STEP round trip: what Open CASCADE's reader changes
        rt = out / f"{path.stem}.roundtrip.step"
        write_step(shape, rt, path.stem)
        row["input"]["roundtrip_fine"] = area_volume(read_step_as(rt)[0], fine)
    for name, lat in lattices(shape).items():
        start = time.perf_counter()
        result = deform_part(shape, lat)
        built = time.perf_counter() - start
        target = out / f"{path.stem}.{name}.step"
        write_part(result, target, path.stem)
        written = time.perf_counter() - start
        check, _ = check_part(shape, target, lat, fine=fine)
        rec = {
            "faces": result.faces,
            "faces_out": check.faces,
            "degrees": {k: list(v) for k, v in result.degrees.items()},
            "curve_degree": result.curve_degree,
            "pcurves": result.pcurves,
            "fit_error": result.fit_error,
            "raised_edges": result.raised.edges,
            "raised_vertices": result.raised.vertices,
            "tolerance_ratio": result.raised.ratio,
            "valid": check.valid,
            "free_edges": [check.file.free_edges, check.input.free_edges],
            "solids": [check.file.solids, check.input.solids],
            "points": check.points,
            "deviation_rel": check.max_deviation / check.diagonal,
            "area": check.file.area,
            "volume": check.file.volume,
            "area_fine": check.area_fine,
            "volume_fine": check.volume_fine,
            "mb": check.megabytes,
            "seconds_build": built,
            "seconds_write": written - built,
            "seconds_check": time.perf_counter() - start - written,
        }
        if fine is not None:
            mem = area_volume(result.shape, fine)
            rec["memory_fine"] = mem
        row[name] = rec
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("parts", nargs="*", type=Path)
    ap.add_argument("--out", type=Path, default=None, help="keep the STEP files here")
    ap.add_argument("--fine", type=float, default=None, help="also integrate adaptively to this relative error")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    parts = args.parts or sorted(SHARED.glob("*.step"))
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        rows = []
        for p in parts:
            row = run(p, out, args.fine)
            rows.append(row)
            print(json.dumps(row), flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
