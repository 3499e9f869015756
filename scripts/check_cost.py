"""What the read-back checks cost per face, this tree against an earlier revision, side by side.

Each run converts one mesh (default: fandisk, degree 2x2x2, 6x6x6, twist 30 + noise 0.01)
and writes it verified, in a fresh process, alternating between this checkout and a
``git worktree`` of ``--base``; it reports the medians of the "checks" stage (and of
the whole write) in ms per face, and their ratio.

Run: python scripts/check_cost.py [--base REV] [--mesh NAME] [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MESHES = ROOT.parent / "shared" / "meshes"

ONE_RUN = """
import json, sys, time
import ffd2step
from ffd2step.app.edits import apply_all, parse
mesh = ffd2step.load(sys.argv[1])
lat = apply_all(ffd2step.default_lattice(mesh, (2, 2, 2), (6, 6, 6)), [parse("twist", "z:30"), parse("noise", "0.01:1")])
c = ffd2step.convert(mesh, lat)
t0 = time.perf_counter()
c.write_step(sys.argv[2])
total = time.perf_counter() - t0
print(json.dumps({"package": ffd2step.__file__, "faces": c.core.face_count, "checks": c.timings["checks"], "write_total": total}))
"""


def run(tree: Path, mesh: Path, out: Path) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", ONE_RUN, str(mesh), str(out)],
        env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"},
        cwd=out.parent,  # not the checkout: "python -c" puts the working directory first on sys.path
        capture_output=True,
        text=True,
        check=True,
    )
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    if not row["package"].startswith(str(tree)):
        raise SystemExit(f"measured {row['package']}, not the tree {tree}")
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="596658c", help="the revision to compare with (default: before the checks)")
    ap.add_argument("--mesh", default="fandisk")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    mesh = MESHES / f"{args.mesh}.obj"
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", str(base), args.base], check=True)
        try:
            rows: dict[str, list[dict]] = {"base": [], "this": []}
            for _ in range(args.repeat):  # interleaved, so both see the same machine
                for name, tree in (("base", base), ("this", ROOT)):
                    rows[name].append(run(tree, mesh, Path(tmp) / f"{name}.step"))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=True)
    faces = rows["this"][0]["faces"]
    result = {"mesh": args.mesh, "faces": {k: v[0]["faces"] for k, v in rows.items()}, "repeat": args.repeat}
    for key in ("checks", "write_total"):
        med = {k: statistics.median(r[key] / r["faces"] * 1e3 for r in v) for k, v in rows.items()}
        result[f"{key}_ms_per_face"] = med
        ratio = statistics.median(t[key] / b[key] for t, b in zip(rows["this"], rows["base"]))
        result[f"{key}_ratio"] = ratio
        print(f"{key}: {med['base']:.3f} -> {med['this']:.3f} ms/face ({faces} faces), ratio {ratio:.2f}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
