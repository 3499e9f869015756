"""How often near-plane hulls fail verification, by degree class.

The hulls of ``tests/test_near_planes.py`` (``tests/hulls.py``): vertices 10^-e to 10^-(e-1) of the
diagonal off interior knot planes, random degrees 1 to 3, both patch modes. Prints
one row per (exponent, class): runs, failures, and the failures' reasons.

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

from hulls import hull_near_planes  # noqa: E402

import ffd2step  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--exponents", type=int, nargs="+", default=[6, 7, 8])
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--min-degree", type=int, default=1)
    args = ap.parse_args()
    runs, fails = collections.Counter(), collections.defaultdict(list)
    with tempfile.TemporaryDirectory() as tmp:
        for exp in args.exponents:
            for seed in range(args.seeds):
                hull, lattice = hull_near_planes(seed, exp, args.min_degree)
                cls = "degree-1 axis" if min(lattice.degree) == 1 else "degrees >= 2"
                for patches in ("box", "region"):
                    runs[exp, cls] += 1
                    try:
                        c = ffd2step.convert(ffd2step.load(hull), lattice, patches=patches)
                        c.write_step(Path(tmp) / "hull.step", samples=300)
                    except ffd2step.Ffd2stepError as e:
                        fails[exp, cls].append(f"seed {seed} {patches}: {type(e).__name__}")
    for key in sorted(runs):
        print(f"1e-{key[0]}  {key[1]:14s} runs {runs[key]:4d}  failures {len(fails[key]):3d}  {fails[key]}")


if __name__ == "__main__":
    main()
