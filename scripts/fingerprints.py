"""SHA-1 of the STEP files a fixed set of conversions writes: run it on two trees
(e.g. a git worktree of the old commit and the checkout) to show a refactor left
the output byte-identical.

    python scripts/fingerprints.py            # this checkout
    python scripts/fingerprints.py /tmp/old   # another tree (its ffd2step is imported)
"""

from __future__ import annotations

import hashlib
import sys
import tempfile
from pathlib import Path

TREE = Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TREE))

import ffd2step  # noqa: E402
from ffd2step.app.edits import noise  # noqa: E402
from ffd2step.geometry.lattice import Lattice, identity_lattice  # noqa: E402

SHARED = Path(__file__).resolve().parents[2] / "shared" / "meshes"


def main() -> None:
    assert Path(ffd2step.__file__).is_relative_to(TREE), ffd2step.__file__
    cases = [(n, TREE / "samples" / n) for n in ("bracket.obj", "cube.stl", "sphere.stl")]
    cases.append(("fandisk", SHARED / "fandisk.obj"))
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in cases:
            mesh = ffd2step.load(path)
            lat0 = identity_lattice(mesh.bounds, (2, 2, 2), (4, 5, 4))
            lattice = Lattice(lat0.degree, lat0.knots, noise(lat0.control_points, lat0.box, 0.03, 7))
            runs = [("exact", "region"), ("exact", "box")]
            if name != "fandisk":
                runs += [("vertex", "region"), ("uniform", "region")]
            for method, patches in runs:
                c = ffd2step.convert(mesh, lattice, patches=patches, method=method)
                out = Path(tmp) / "out.step"
                c.write_step(out, samples=100, verify=method == "exact")
                print(f"{name:12s} {method:8s} {patches:7s} {hashlib.sha1(out.read_bytes()).hexdigest()}")


if __name__ == "__main__":
    main()
