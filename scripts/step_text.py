"""How the STEP text reaches the file: printed whole (``Print``) against line by line,
in time and in peak memory, side by side (``occ_impl.step.LINES_PRINTED_WHOLE``).

For each mesh and each way, ``--repeat`` processes of their own (alternating which
goes first): one conversion (the benchmarks' lattice: degree 2x2x2, 6x6x6 control
points, twisted 30 degrees plus noise 0.01), then one ``write_step`` of its shape.
Each prints the write's seconds and the process's peak RSS before and after the
write (``ru_maxrss``: the write raises it only where it is the peak so far); this
prints the medians, the lines and the file's size, and checks that both ways wrote
the same bytes.

    python scripts/step_text.py --meshes fandisk rocker-arm --repeat 3
"""

from __future__ import annotations

import argparse
import filecmp
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
WAYS = {"whole": 10**12, "lines": 0}

CHILD = """
import json, resource, sys, time
sys.path[:0] = [{here!r}, {root!r}]
from bench.cases import LATTICE
from bench.common import load
import ffd2step
from ffd2step.occ_impl import step
step.LINES_PRINTED_WHOLE = {whole}
mesh = load({mesh!r})
shape = ffd2step.convert(mesh, LATTICE.build(mesh)).shape
del mesh
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
step.write_step(shape, {path!r}, "part")
seconds = time.perf_counter() - t0
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({{"write_s": seconds, "peak_before_mb": before / 1024, "peak_after_mb": after / 1024}}))
"""


def one(mesh: str, way: str, path: Path) -> dict:
    code = CHILD.format(here=str(HERE), root=str(HERE.parent), whole=WAYS[way], mesh=mesh, path=str(path))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(run.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--meshes", nargs="+", default=["fandisk"])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for mesh in args.meshes:
            got: dict[str, list[dict]] = {way: [] for way in WAYS}
            paths = {way: Path(tmp) / way / "part.step" for way in WAYS}  # one name: the header holds it
            for path in paths.values():
                path.parent.mkdir(exist_ok=True)
            for r in range(args.repeat):
                for way in list(WAYS)[:: 1 if r % 2 == 0 else -1]:
                    got[way].append(one(mesh, way, paths[way]))
            same = filecmp.cmp(paths["whole"], paths["lines"], shallow=False)
            lines = paths["whole"].read_bytes().count(b"\n")
            size = paths["whole"].stat().st_size / 1e6
            med = {w: {k: statistics.median(g[k] for g in got[w]) for k in got[w][0]} for w in WAYS}
            print(f"{mesh}: {lines:,} lines, {size:.1f} MB, same bytes {same}, medians of {args.repeat}:")
            for w in WAYS:
                m = med[w]
                print(
                    f"  {w:5s} write {m['write_s']:6.2f} s, peak RSS {m['peak_before_mb']:6.0f} MB before the write, "
                    f"{m['peak_after_mb']:6.0f} MB after"
                )
            print(
                f"  lines / whole: write time {med['lines']['write_s'] / med['whole']['write_s']:.2f}, "
                f"peak after {med['lines']['peak_after_mb'] / med['whole']['peak_after_mb']:.2f}"
            )
            if not same:
                return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
