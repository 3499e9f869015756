"""How often near-plane hulls fail verification, by degree class.

The hulls of ``tests/test_near_planes.py`` (``tests/hulls.py``): vertices 10^-(e+1) to 10^-e of
the diagonal off interior knot planes, random degrees 1 to 3, both patch modes. Prints
one row per (exponent, class): runs, failures, the failures' reasons, and how many
runs (and failures) have a vertex in the window of a C^0 knot plane where neither
choice holds (docs/design.md, "Tolerances"): within the plane's band, so counted as
on it, but off it by more than KINK_ERROR / jump (the band was floored at
WELD_FLOOR_FACTOR confusions, the narrowest sliver Open CASCADE holds).

    python scripts/near_planes.py --exponents 6 7 8 --seeds 40
    python scripts/near_planes.py --exponents 4 5 6 --seeds 25 --min-degree 2
"""

from __future__ import annotations

import argparse
import collections
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import numpy as np  # noqa: E402
from hulls import hull_near_planes  # noqa: E402

import ffd2step  # noqa: E402
from ffd2step import tolerances as tol  # noqa: E402
from ffd2step.core.local import run_tolerances  # noqa: E402
from ffd2step.geometry.knot_planes import gradient_jumps, plane_bands  # noqa: E402


def in_window(mesh, lattice) -> bool:
    """Whether a vertex lies within a C^0 plane's band but more than KINK_ERROR / jump off it."""
    local = lattice.frame.to_local(mesh.vertices[np.unique(mesh.indices)])
    bands, jumps = plane_bands(lattice, run_tolerances(mesh, lattice)), gradient_jumps(lattice)
    for a in range(3):
        b = lattice.breakpoints(a)
        d = np.abs(local[:, a, None] - b[None, 1:-1])
        hit = (d <= bands[a][None, 1:-1]) & (d * jumps[a][None, 1:-1] > tol.KINK_ERROR)
        if np.any(hit):
            return True
    return False


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--exponents", type=int, nargs="+", default=[6, 7, 8])
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--min-degree", type=int, default=1)
    args = ap.parse_args()
    runs, fails = collections.Counter(), collections.defaultdict(list)
    window, window_fails = collections.Counter(), collections.Counter()
    with tempfile.TemporaryDirectory() as tmp:
        for exp in args.exponents:
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                hull, lattice = hull_near_planes(seed, exp, args.min_degree)
                cls = "degree-1 axis" if min(lattice.degree) == 1 else "degrees >= 2"
                mesh = ffd2step.load(hull)
                windowed = in_window(mesh, lattice)
                for patches in ("box", "region"):
                    runs[exp, cls] += 1
                    window[exp, cls] += windowed
                    try:
                        c = ffd2step.convert(mesh, lattice, patches=patches)
                        c.write_step(Path(tmp) / "hull.step", samples=300)
                    except ffd2step.Ffd2stepError as e:
                        fails[exp, cls].append(f"seed {seed} {patches}: {type(e).__name__}")
                        window_fails[exp, cls] += windowed
    for key in sorted(runs):
        print(
            f"1e-{key[0]}  {key[1]:14s} runs {runs[key]:4d}  failures {len(fails[key]):3d}  "
            f"in the window: runs {window[key]:3d}, failures {window_fails[key]:3d}  {fails[key]}"
        )


if __name__ == "__main__":
    main()
