"""What the core computes: :class:`CoreResult`, every stage's output for one mesh and
lattice.

Owns: the core's result type. Layer ``core`` (after every stage it holds the output
of): may import the base modules, ``geometry``, ``io``, ``mesh`` and the earlier core
stages.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import polygons as pg
from ..geometry.lattice import Lattice
from ..mesh.polygon_mesh import PolygonMesh
from ..settings import FrameKind, PatchMode
from .cutting import CutMesh
from .edges import Edges
from .faces import Faces
from .surfaces import Surfaces


@dataclass(frozen=True, kw_only=True)
class CoreResult:
    """All the core computes, stage by stage.

    polygon_region : (p,) int, the planar region of each input polygon (None for a baseline)
    vertex_images : (n, 3) float, where the B-rep vertex of every point of ``cut`` goes:
        the lattice there, or between its faces' values (:func:`.edges.point_images`)
    method : "exact", or a baseline of :mod:`.baselines` ("vertex", "uniform")
    """

    mesh: PolygonMesh
    lattice: Lattice
    frames: FrameKind | None
    patches: PatchMode
    method: str
    polygon_region: np.ndarray | None
    cut: CutMesh
    faces: Faces
    surfaces: Surfaces
    edges: Edges
    vertex_images: np.ndarray
    timings: dict = field(default_factory=dict)

    @property
    def face_count(self) -> int:
        return self.faces.count

    @property
    def image_diagonal(self) -> float:
        """The diagonal of the deformed vertices' bounding box: the scale of every
        relative tolerance and deviation of the output."""
        return float(np.linalg.norm(self.vertex_images.max(axis=0) - self.vertex_images.min(axis=0)))

    def shape_face_order(self) -> np.ndarray:
        """(f,) int: core face ids in the order the B-rep holds them: component by
        component (one shell each) in the mesh's shell order (each solid's outer shell,
        then its voids: :meth:`.PolygonMesh.shell_order`); in each, the face of
        largest image area first, then core order. Open CASCADE's STEP reader orients
        a solid by classifying from its shell's first face, and from a sliver it can
        turn the solid inside out (docs/design.md, "Open CASCADE facts")."""
        faces = self.faces
        place = np.empty(self.mesh.closed.size, dtype=np.int64)
        place[self.mesh.shell_order()] = np.arange(self.mesh.closed.size)
        comp = place[faces.groups.component[faces.face_group]]
        piece_area = np.linalg.norm(pg.newell_normals(self.vertex_images, self.cut.indices, self.cut.offsets), axis=1)
        placed = faces.sub_face >= 0  # a piece face_of_pieces could not place has -1
        area = np.bincount(faces.sub_face[placed], weights=piece_area[placed], minlength=faces.count)
        biggest = np.lexsort((-area, comp))
        first = np.zeros(faces.count, dtype=bool)
        first[biggest[np.r_[True, comp[biggest[1:]] != comp[biggest[:-1]]]]] = True
        return np.lexsort((np.arange(faces.count), ~first, comp))

    def shell_counts(self) -> tuple[int, int, int]:
        """(shells, solids, voids) of the B-rep: a shell per component that has faces;
        of those, a solid per outward closed one, a void per inward closed one."""
        comp = np.unique(self.faces.groups.component[self.faces.face_group])
        closed, void = self.mesh.closed[comp], self.mesh.void[comp]
        return len(comp), int(np.sum(closed & ~void)), int(np.sum(closed & void))

    def statistics(self) -> dict:
        """Counts as the report JSON names them. In box mode ``sub_polygons`` and
        ``patches`` are the paper's (Table 2); in region mode the pieces after
        oblique cutting and the B-spline surfaces."""
        s = self.surfaces
        big = np.sort(s.bidegree, axis=1)[:, ::-1]  # larger degree first
        hist = {f"{p}x{q}": int(n) for (p, q), n in zip(*np.unique(big, axis=0, return_counts=True))}
        mx = tuple(int(x) for x in big[np.lexsort((big[:, 1], big[:, 0]))[-1]]) if len(big) else (0, 0)
        return {
            "input": {"vertices": int(len(np.unique(self.mesh.indices))), "polygons": self.mesh.polygon_count},
            "method": str(self.method),
            "patch_mode": str(self.patches),
            "sub_polygons": self.cut.count,
            "patches": s.count,
            "interior_knots": int(len(s.u_knots.values) + len(s.v_knots.values)),
            "faces": self.face_count,
            "edges": self.edges.count,
            "control_points": s.control_point_count(),
            "max_bidegree": list(mx),
            "bidegrees": hist,
            "components": int(self.mesh.closed.size),
            "closed_components": int(self.mesh.closed.sum()),
            "voids": self.mesh.void_count,
            "overlapping_components": int(self.mesh.overlap.sum()),
        }
