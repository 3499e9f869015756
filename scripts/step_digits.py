"""The cost of writing every real with 17 significant digits against Open CASCADE's own
12 or 13, side by side.

For each mesh: one conversion (the benchmarks' lattice: degree 2x2x2, 6x6x6 control
points, twisted 30 degrees plus noise 0.01), then ``--repeat`` rounds of writing its
shape with ``occ_impl.write_step`` and reading the file back with ``read_step``, once
with ffd2step's writer (``REAL_FORMAT``) and once with ``STEPControl_Writer.Write``
(everything else equal: settings, names, header), alternating which goes first.
Prints the medians of write and read seconds, the file sizes and the ratios.

    python scripts/step_digits.py --meshes fandisk rocker-arm --repeat 3
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench.cases import LATTICE  # noqa: E402
from bench.common import load  # noqa: E402

import ffd2step  # noqa: E402
from ffd2step.occ_impl import step  # noqa: E402


def _occt_write(w, path: Path) -> None:
    if w.Write(str(path)) != step.IFSelect_RetDone:
        raise RuntimeError(f"STEPControl_Writer.Write failed on {path}")


@contextmanager
def writer(kind: str):
    """``occ_impl.step`` writing its model with ffd2step's writer ("17") or with
    ``STEPControl_Writer.Write`` ("occt")."""
    own = step._write_model
    if kind == "occt":
        step._write_model = _occt_write
    try:
        yield
    finally:
        step._write_model = own


def round_trip(shape, path: Path, kind: str) -> tuple[float, float]:
    """(write seconds, read seconds) of ``shape`` through ``path``."""
    with writer(kind):
        t0 = time.perf_counter()
        step.write_step(shape, path, "part")
        t1 = time.perf_counter()
    step.read_step(path)
    return t1 - t0, time.perf_counter() - t1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", nargs="+", default=["fandisk", "rocker-arm"])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print("| mesh | faces | write s, 17 / OCCT | read s, 17 / OCCT | write+read ratio | MB, 17 / OCCT |")
    print("|---|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.meshes:
            mesh = load(name)
            if mesh is None:
                print(f"| {name} | absent |", file=sys.stderr)
                continue
            c = ffd2step.convert(mesh, LATTICE.build(mesh))
            shape = c.shape
            times = {"17": [], "occt": []}
            for i in range(args.repeat):
                for kind in ("17", "occt") if i % 2 == 0 else ("occt", "17"):
                    times[kind].append(round_trip(shape, Path(tmp) / f"{kind}.step", kind))
            med = {k: [statistics.median(t[j] for t in v) for j in range(2)] for k, v in times.items()}
            size = {k: (Path(tmp) / f"{k}.step").stat().st_size / 1e6 for k in times}
            ratio = sum(med["17"]) / sum(med["occt"])
            print(
                f"| {name} | {c.core.face_count} | {med['17'][0]:.2f} / {med['occt'][0]:.2f} | "
                f"{med['17'][1]:.2f} / {med['occt'][1]:.2f} | {ratio:.2f} | {size['17']:.1f} / {size['occt']:.1f} |"
            )


if __name__ == "__main__":
    main()
