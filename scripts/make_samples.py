"""Write the project's small sample meshes into samples/ (deterministic).

- cube.stl: the paper's 12-triangle unit cube (Table 2, Fig. 7 row)
- bracket.obj: a CAD-like part with planar faces and a through hole, as planar quads
- sphere.stl: an icosphere (320 triangles), a curved closed mesh

Run: python scripts/make_samples.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

OUT = Path(__file__).resolve().parent.parent / "samples"


def cube() -> trimesh.Trimesh:
    m = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    m.apply_translation((0.5, 0.5, 0.5))
    return m


def bracket() -> tuple[np.ndarray, list[list[int]]]:
    """An L-bracket: a 40 x 30 x 6 base with a 6 x 30 x 26 upright, and a 14 x 10 hole through the base."""
    # the L profile in (x, z), extruded along y
    prof = [(0, 0), (40, 0), (40, 6), (6, 6), (6, 32), (0, 32)]
    ny = 30.0
    verts = [(x, 0.0, z) for x, z in prof] + [(x, ny, z) for x, z in prof]
    n = len(prof)
    faces: list[list[int]] = []
    # walls of the L (outward normals), skipping the base's bottom and top where the hole cuts
    for i in range(n):
        j = (i + 1) % n
        if i in (0, 2):  # bottom (z=0) and top of the base (z=6) get the hole
            continue
        faces.append([i, n + i, n + j, j])
    # end caps y = 0 (normal -y: the profile runs counter-clockwise in x, z) and y = 30;
    # planar but not convex, so ffd2step splits them
    faces.append(list(range(n)))
    faces.append([n + k for k in reversed(range(n))])
    # base bottom (z=0) and top (z=6) with a rectangular hole x in [18, 32], y in [10, 20]
    hx0, hx1, hy0, hy1 = 18.0, 32.0, 10.0, 20.0

    def ring(z: float, xa: float, xb: float, up: bool) -> None:
        base = len(verts)
        outer = [(xa, 0, z), (xb, 0, z), (xb, ny, z), (xa, ny, z)]
        inner = [(hx0, hy0, z), (hx1, hy0, z), (hx1, hy1, z), (hx0, hy1, z)]
        verts.extend(outer + inner)
        o, h = list(range(base, base + 4)), list(range(base + 4, base + 8))
        for k in range(4):
            q = [o[k], o[(k + 1) % 4], h[(k + 1) % 4], h[k]]
            faces.append(q if up else q[::-1])
        return h

    h_bot = ring(0.0, 0.0, 40.0, up=False)
    h_top = ring(6.0, 6.0, 40.0, up=True)
    # the hole's walls, facing into the hole
    for k in range(4):
        a, b = h_bot[k], h_bot[(k + 1) % 4]
        c, d = h_top[(k + 1) % 4], h_top[k]
        faces.append([a, d, c, b])
    v = np.array(verts, dtype=float)
    # weld duplicates (ring corners coincide with profile corners)
    uniq, inv = np.unique(v, axis=0, return_inverse=True)
    faces = [[int(inv.ravel()[i]) for i in f] for f in faces]
    return uniq, faces


def write_obj(path: Path, v: np.ndarray, faces: list[list[int]]) -> None:
    lines = ["# ffd2step sample: L-bracket with a through hole (planar quads and n-gons)"]
    lines += [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in v]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    OUT.mkdir(exist_ok=True)
    cube().export(OUT / "cube.stl")
    v, f = bracket()
    write_obj(OUT / "bracket.obj", v, f)
    trimesh.creation.icosphere(subdivisions=2, radius=10.0).export(OUT / "sphere.stl")
    for p in sorted(OUT.iterdir()):
        print(p.name, p.stat().st_size)


if __name__ == "__main__":
    main()
