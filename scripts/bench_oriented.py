"""Oriented lattices over part of a model against the axis-aligned whole-part lattice.

For each mesh: a 6x6x6 degree-2 lattice in a box rotated by (10, -15, 20) degrees
over the lower half of the part (in the box's own w), control points moved at
random by 0.02 of the diagonal but the two layers on the face the part crosses
(so C^1 there); and the axis-aligned 6x6x6 identity lattice over the whole part,
moved the same way. Faces (and how many are planar: bidegree 1x1), the STEP size,
and the median time of ``--repeat`` verified conversions (convert + write_step),
the two lattices alternating in one run.

    python scripts/bench_oriented.py --meshes fandisk rocker-arm --repeat 3
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import ffd2step
from ffd2step.geometry.box_frame import rotated_box
from ffd2step.geometry.lattice import Lattice, identity_lattice

SHARED = Path(__file__).resolve().parents[2] / "shared" / "meshes"


def moved(lat0: Lattice, keep_top: int, amplitude: float, seed: int = 0) -> Lattice:
    cp = lat0.control_points.copy()
    sel = np.zeros(cp.shape[:3], dtype=bool)
    sel[:, :, : cp.shape[2] - keep_top] = True
    cp[sel] += np.random.default_rng(seed).uniform(-1, 1, (int(sel.sum()), 3)) * amplitude
    return Lattice(lat0.degree, lat0.knots, cp, frame=lat0.frame)


def lattices(mesh) -> dict[str, Lattice]:
    amp = 0.02 * mesh.diagonal
    frame, b = rotated_box((10, -15, 20), points=mesh.vertices[np.unique(mesh.indices)])
    b = b.copy()
    pad = 0.01 * mesh.diagonal
    b[0] -= pad
    b[1, :2] += pad
    b[1, 2] = 0.5 * (b[0, 2] + b[1, 2])
    half = moved(identity_lattice(b, (2, 2, 2), (6, 6, 6), frame=frame), 2, amp)
    whole = moved(identity_lattice(mesh.bounds, (2, 2, 2), (6, 6, 6)), 0, amp)
    return {"rotated, half the part": half, "axis-aligned, whole part": whole}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", nargs="+", default=["fandisk", "rocker-arm"])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(
        "| mesh | lattice | faces | planar faces | STEP (MB) | crossed faces | time (s, median) | time / axis-aligned |"
    )
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.meshes:
            mesh = ffd2step.load(SHARED / f"{name}.obj")
            lats = lattices(mesh)
            times: dict[str, list[float]] = {label: [] for label in lats}
            rows = {}
            for r in range(args.repeat):
                # the two lattices alternate, so that a slow spell of the machine hits both
                for label in list(lats)[:: 1 if r % 2 == 0 else -1]:
                    step = Path(tmp) / f"{name}.step"
                    t0 = time.perf_counter()
                    c = ffd2step.convert(mesh, lats[label])
                    c.write_step(step)
                    times[label].append(time.perf_counter() - t0)
                    stats = c.statistics()
                    planar = stats["bidegrees"].get("1x1", 0)
                    rows[label] = (
                        stats["faces"],
                        planar,
                        step.stat().st_size / 1e6,
                        stats.get("box_faces_crossed", {}),
                    )
            for label in lats:
                print(f"  {name} {label}: {times[label]}", file=sys.stderr)
            base = statistics.median(times["axis-aligned, whole part"])
            for label, (faces, planar, mb, crossed) in rows.items():
                t = statistics.median(times[label])
                print(
                    f"| {name} | {label} | {faces:,} | {planar:,} | {mb:.1f} | {crossed or '-'} | {t:.1f} | {t / base:.2f} |"
                )


if __name__ == "__main__":
    main()
