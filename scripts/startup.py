"""Wall time of short commands, each the median of ``--runs`` processes, side by side
in one run (the machine is noisy: compare the rows with each other, not with another
day's): ``ffd2step --help``; importing Open CASCADE's STEP module alone (any use of
OCP costs that: it is one large extension); and ``convert`` of a small part with
``--no-verify`` and verified; then, through the Python API in one process that has
imported everything and converted the part once, the median of ``--runs`` verified
conversions of it (a shape-optimisation loop's cost per design).

    python scripts/startup.py                        # this checkout
    python scripts/startup.py --tree /tmp/old        # another checkout (git archive COMMIT | tar -x -C DIR)
    python scripts/startup.py --mesh part.stl --runs 11
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def timed(cmd: list[str], env: dict, runs: int) -> float:
    """The median wall time of ``runs`` processes of ``cmd`` (each must exit 0)."""
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        subprocess.run(cmd, env=env, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tree", type=Path, default=ROOT, help="the checkout whose ffd2step runs (default: this one)")
    ap.add_argument("--mesh", type=Path, default=ROOT / "samples" / "bracket.obj", help="the small part")
    ap.add_argument("--runs", type=int, default=7, help="processes per row (default 7)")
    args = ap.parse_args()
    env = {**os.environ, "PYTHONPATH": str(args.tree.resolve())}
    ffd = [sys.executable, "-m", "ffd2step"]
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "part.step")
        rows = [
            ("ffd2step --help", [*ffd, "--help"]),
            ('python -c "import OCP.STEPControl"', [sys.executable, "-c", "import OCP.STEPControl"]),
            (f"convert {args.mesh.name} --no-verify", [*ffd, "convert", str(args.mesh), "-o", out, "--no-verify"]),
            (f"convert {args.mesh.name} (verified)", [*ffd, "convert", str(args.mesh), "-o", out]),
        ]
        print(f"| command (median of {args.runs} processes) | seconds |\n|---|---:|")
        for label, cmd in rows:
            print(f"| `{label}` | {timed(cmd, env, args.runs):.3f} |", flush=True)
        loop = subprocess.run(
            [sys.executable, "-c", _API_LOOP, str(args.mesh), out, str(args.runs)],
            env=env,
            check=True,
            capture_output=True,
            text=True,
        )
        print(f"| API, warm process: convert + write_step verified ({args.mesh.name}) | {float(loop.stdout):.3f} |")


#: Run in a process of its own: one warm-up conversion, then the median of N.
_API_LOOP = """
import statistics, sys, time
import ffd2step
from ffd2step.app.lattice_setup import make_lattice
from ffd2step.settings import Settings

mesh_path, out, runs = sys.argv[1], sys.argv[2], int(sys.argv[3])
settings = Settings(deformations=(("twist", "z:30"),))

def once():
    mesh = ffd2step.load(mesh_path)
    rep = ffd2step.convert(mesh, make_lattice(mesh, settings)).write_step(out)
    assert rep.passed, rep.failures

once()
times = []
for _ in range(runs):
    t = time.perf_counter()
    once()
    times.append(time.perf_counter() - t)
print(statistics.median(times))
"""


if __name__ == "__main__":
    main()
