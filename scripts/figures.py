"""Headless figures (PNG) for the README and docs.

``docs/exact-vs-vertex.png``: the 12-triangle cube in a 4x4x4 degree-2 lattice,
twisted by 60 degrees: traditional FFD moves the 8 vertices and keeps 12 flat
triangles; ffd2step's exact image is curved. The exact panel is drawn from the
lattice evaluated on a fine subdivision of the cut pieces, which is what the STEP
faces are (to 1e-13).

Run: python scripts/figures.py
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import trimesh  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from ffd2step import core, load  # noqa: E402
from ffd2step import polygons as pg  # noqa: E402
from ffd2step.deform import twist  # noqa: E402
from ffd2step.lattice import Lattice, identity_lattice  # noqa: E402

DOCS = Path(__file__).resolve().parent.parent / "docs"


def main() -> None:
    cube = trimesh.creation.box(extents=(1, 1, 1))
    cube.apply_translation((0.5, 0.5, 0.5))
    mesh = load(cube)
    lat0 = identity_lattice(mesh.bounds, (2, 2, 2), (4, 4, 4))
    lat = Lattice(lat0.degree, lat0.knots, twist(lat0.control_points, lat0.box, 2, 60.0))

    fig = plt.figure(figsize=(10, 5.4), dpi=110)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    tri = mesh.triangles()
    moved = lat.evaluate(mesh.vertices)
    ax.add_collection3d(Poly3DCollection(moved[tri], facecolor="#9db4d6", edgecolor="#203050", linewidth=0.8))
    ax.set_title("vertex-only FFD: 12 flat triangles")

    ax = fig.add_subplot(1, 2, 2, projection="3d")
    r = core.deform(mesh, lat)
    cm = r.cut
    pieces, piece_poly = pg.fan_triangles(cm.indices, cm.offsets)
    group = r.sub_group[piece_poly]
    v, f = cm.vertices, pieces
    for _ in range(4):
        (
            v,
            f,
        ) = trimesh.remesh.subdivide(v, f)[:2]
        group = np.repeat(group, 4)
    w = lat.evaluate(v)
    colours = plt.cm.tab20(group % 20)
    ax.add_collection3d(Poly3DCollection(w[f], facecolor=colours, edgecolor="none"))
    ax.set_title(f"ffd2step: exact image, {r.face_count} trimmed Bezier faces")
    for ax in fig.axes:
        ax.set_xlim(-0.2, 1.2)
        ax.set_ylim(-0.2, 1.2)
        ax.set_zlim(0, 1)
        ax.view_init(elev=22, azim=-55)
        ax.set_axis_off()
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.92, wspace=0)
    DOCS.mkdir(exist_ok=True)
    fig.savefig(DOCS / "exact-vs-vertex.png")
    print(DOCS / "exact-vs-vertex.png")


if __name__ == "__main__":
    main()
