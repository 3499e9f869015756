"""The exact core: the paper's Fig. 1 pipeline, from a cleaned mesh to surfaces and
edges. Pure numpy; :mod:`ffd2step.occ_impl` builds the B-rep from a
:class:`CoreResult`.

:func:`deform` runs the stages in order, one module each:

1. :func:`.box.clamp_to_box`: the vertices, inside the lattice's box;
2. :func:`.regions.coplanar_regions`: coplanar regions of the input polygons;
3. :func:`.frames.make_frames`: one frame and bidegree per region (Table 1, skew frames;
   bidegree (1, 1) for the regions :func:`.regions.identity_regions` finds, where the
   lattice is the identity: region mode keeps them whole and planar);
4. :func:`.cutting.cut`: pieces inside one knot box (Sect. 3.2);
5. :func:`.faces.make_faces`: groups, parameter rectangles, loops and faces;
6. :func:`.surfaces.make_surfaces`: one Bézier or B-spline surface per group (Sect. 3.4);
7. :func:`.edges.make_edges`: one exact curve per boundary segment.

Two ways to make patches (:class:`PatchMode`, docs/design.md "Region mode"):
``box``, the paper's, cuts by every knot plane and makes one Bézier patch per
coplanar group per knot box; ``region``, the default, cuts a planar region only by
the planes of the axes its frame's σ reads, and makes one B-spline surface per
region and slab, with interior v-knots where the other planes cross it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from . import polygons as pg
from . import tolerances as tol
from .box import clamp_to_box, local_snap, thin_side
from .cutting import CutMesh, cut
from .edges import Edges, make_edges, point_images
from .faces import Faces, make_faces
from .frames import FrameKind, make_frames
from .lattice import Lattice
from .mesh import PolygonMesh
from .regions import coplanar_regions, identity_regions, plane_crossings
from .surfaces import Surfaces, make_surfaces


class PatchMode(StrEnum):
    """How planar regions become surfaces; ``none`` for the baselines, which make
    one flat face per triangle (:mod:`.baselines`)."""

    REGION = "region"
    BOX = "box"
    NONE = "none"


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


def deform(
    mesh: PolygonMesh,
    lattice: Lattice,
    frames: FrameKind | str = FrameKind.SKEW,
    patches: PatchMode | str = PatchMode.REGION,
) -> CoreResult:
    """Run the core on a cleaned mesh: every stage of the paper's Fig. 1 before the B-rep."""
    frames, patches = FrameKind(frames), PatchMode(patches)
    region_mode = patches is PatchMode.REGION
    snap = local_snap(mesh, lattice)  # every length below is in the lattice's local coordinates
    t0 = time.perf_counter()
    vertices = clamp_to_box(mesh, lattice)
    local_diagonal = mesh.diagonal / lattice.frame.min_scale
    regions = coplanar_regions(vertices, mesh.indices, mesh.offsets, mesh.component, local_diagonal)
    crossings = plane_crossings(vertices, mesh.indices, mesh.offsets, regions, lattice, snap) if region_mode else None
    # region mode: where the lattice is the identity over a region (outside the box of
    # a lattice over part of a model) the region keeps its plane, uncut
    flat = np.zeros(regions.count, dtype=bool)
    if region_mode:
        flat = identity_regions(vertices, mesh.indices, mesh.offsets, regions, lattice, snap)
    region_frames = make_frames(regions.normal, lattice.degree, frames, crossings, flat)
    # region mode cuts by the planes of every axis σ reads (the oblique ones and the
    # σ-only one), so that no face has interior u-knots: Open CASCADE's default
    # integration runs one Gauss rule over u (docs/design.md, "Open CASCADE facts");
    # the τ-only planes stay interior v-knots
    axes = ((region_frames.a != 0) & ~flat[:, None])[regions.region] if region_mode else None
    pieces = cut(vertices, mesh.indices, mesh.offsets, lattice, snap, axes)
    t1 = time.perf_counter()
    # a corner farther off its region's plane than coplanarity allows was moved off it
    # (by the weld, or an input vertex of a region merged by its polygons' mean offset)
    on_plane = tol.COPLANAR_OFFSET_REL * local_diagonal
    faces = make_faces(pieces, regions, region_frames, thin_side(lattice), lattice, on_plane, region_mode)
    t2 = time.perf_counter()
    surfaces = make_surfaces(lattice, faces.groups, region_mode, snap, identity=flat[faces.groups.region])
    vertex_images, split = point_images(pieces, faces, surfaces, lattice, mesh.diagonal, snap)
    edges = make_edges(pieces, faces, lattice, vertex_images, snap, split)
    t3 = time.perf_counter()
    return CoreResult(
        mesh=mesh,
        lattice=lattice,
        frames=frames,
        patches=patches,
        method="exact",
        polygon_region=regions.region,
        cut=pieces,
        faces=faces,
        surfaces=surfaces,
        edges=edges,
        vertex_images=vertex_images,
        timings={"cutting": t1 - t0, "grouping": t2 - t1, "interpolation": t3 - t2},
    )
