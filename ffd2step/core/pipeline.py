"""The exact core: the paper's Fig. 1 pipeline, from a cleaned mesh to surfaces and
edges. Pure numpy; :mod:`ffd2step.occ_impl` builds the B-rep from a
:class:`CoreResult`.

:func:`run` runs the stages in order, one module each:

1. :func:`.local.clamp_to_box`: the vertices, inside the lattice's box;
2. :func:`.regions.coplanar_regions`: coplanar regions of the input polygons;
3. :func:`.surface_frames.make_frames`: one frame and bidegree per region (Table 1, skew frames;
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

Owns: :func:`run`, the order of the stages. Layer ``core``: may import base,
``geometry``, ``io``, ``mesh`` and the core stages that run before it.
"""

from __future__ import annotations

import time

import numpy as np

from .. import tolerances as tol
from ..geometry.lattice import Lattice
from ..mesh.polygon_mesh import PolygonMesh
from ..settings import FrameKind, PatchMode
from .cutting import cut
from .edges import make_edges, point_images
from .faces import make_faces
from .local import clamp_to_box, run_tolerances
from .regions import coplanar_regions, identity_regions, plane_crossings
from .result import CoreResult
from .surface_frames import make_frames
from .surfaces import make_surfaces


def run(
    mesh: PolygonMesh,
    lattice: Lattice,
    frames: FrameKind | str = FrameKind.SKEW,
    patches: PatchMode | str = PatchMode.REGION,
    lengths: tol.RunTolerances | None = None,
) -> CoreResult:
    """Run the core on a cleaned mesh: every stage of the paper's Fig. 1 before the B-rep.

    lengths : the run's tolerances, world and local (by default :func:`.local.run_tolerances`)
    """
    frames, patches = FrameKind(frames), PatchMode(patches)
    region_mode = patches is PatchMode.REGION
    lengths = lengths or run_tolerances(mesh, lattice)
    t0 = time.perf_counter()
    vertices = clamp_to_box(mesh, lattice, lengths)  # the core works in local coordinates from here
    regions = coplanar_regions(vertices, mesh.indices, mesh.offsets, mesh.component, lengths.local_diagonal)
    crossings = None
    if region_mode:
        crossings = plane_crossings(vertices, mesh.indices, mesh.offsets, regions, lattice, lengths)
    # region mode: where the lattice is the identity over a region (outside the box of
    # a lattice over part of a model) the region keeps its plane, uncut
    flat = np.zeros(regions.count, dtype=bool)
    if region_mode:
        flat = identity_regions(vertices, mesh.indices, mesh.offsets, regions, lattice, lengths)
    region_frames = make_frames(regions.normal, lattice.degree, frames, crossings, flat)
    # region mode cuts by the planes of every axis σ reads (the oblique ones and the
    # σ-only one), so that no face has interior u-knots: Open CASCADE's default
    # integration runs one Gauss rule over u (docs/design.md, "Open CASCADE facts");
    # the τ-only planes stay interior v-knots
    axes = ((region_frames.a != 0) & ~flat[:, None])[regions.region] if region_mode else None
    pieces = cut(vertices, mesh.indices, mesh.offsets, lattice, lengths, axes)
    t1 = time.perf_counter()
    # a corner farther off its region's plane than coplanarity allows (local_on_plane) was
    # moved off it (by the weld, or an input vertex of a region merged by its polygons'
    # mean offset)
    faces = make_faces(
        pieces, regions, region_frames, lengths.local_thin_side, lattice, lengths.local_on_plane, region_mode
    )
    t2 = time.perf_counter()
    surfaces = make_surfaces(lattice, faces.groups, region_mode, lengths, identity=flat[faces.groups.region])
    vertex_images, split = point_images(pieces, faces, surfaces, lattice, lengths)
    edges = make_edges(pieces, faces, lattice, vertex_images, lengths, split)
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
