"""The cleaned mesh's data types: :class:`PolygonMesh` (convex planar polygons in shells
and solids), the report of what cleaning changed, and the input's own measures.

Owns: the data types of the ``mesh`` layer. Layer ``mesh``: may import the base modules,
:mod:`ffd2step.geometry` and :mod:`ffd2step.io`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import polygons as pg


@dataclass
class MeshReport:
    """What cleaning the input changed."""

    input_vertices: int = 0
    input_polygons: int = 0
    merged_vertices: int = 0
    dropped_degenerate: int = 0
    dropped_duplicate: int = 0
    #: polygons of zero-thickness fins (a face folded onto its reverse) on a body, and
    #: of closed components thinner than the coincident distance beside a body
    dropped_folded: int = 0
    split_polygons: int = 0
    #: vertices inserted into the edges they lie on (T-junctions, the holes of dropped faces)
    split_at_t_junctions: int = 0
    flipped_components: int = 0
    repaired_winding: int = 0
    #: edges of more than two polygons paired about the edge (bodies touching there)
    touching_edges: int = 0
    #: edges of more than two polygons where some stay unpaired (non-manifold)
    unpaired_edges: int = 0
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True, kw_only=True)
class InputPolygons:
    """What the input's polygons measure, taken before any cleaning or triangulation:
    the root of the verification's input invariant (``docs/design.md``, "Verification").

    area : (s,) float, Newell area of each input polygon
    perimeter : (s,) float
    planar : (s,) bool, all corners within ``tol.PLANAR_REL`` of the polygon's plane
        (the area of a non-planar polygon depends on how it is triangulated)
    """

    area: np.ndarray
    perimeter: np.ndarray
    planar: np.ndarray


@dataclass(frozen=True, kw_only=True)
class RawPolygons:
    """The mesh's arrays as read, before any cleaning: what verification measures the
    file against and what the file's header digests (``docs/design.md``, "Verification").

    vertices : (n, 3) float; indices, offsets : ragged polygons, in their own winding
    """

    vertices: np.ndarray
    indices: np.ndarray
    offsets: np.ndarray


@dataclass
class PolygonMesh:
    """Vertices and convex planar polygons, in shells and solids.

    vertices : (n, 3) float
    indices, offsets : ragged polygons (see :mod:`ffd2step.geometry.polygons`)
    component : (p,) int, connected component (shell) of each polygon, through the
        pairs of :func:`.shells.pair_polygons`
    closed : (c,) bool, whether each component is closed
    solid : (c,) int, the solid each closed component bounds (-1 for an open one)
    void : (c,) bool, the component is an inner shell of its solid (faces inward)
    overlap : (c,) bool, the component is a body that overlaps another (a solid of
        its own, said in the notes)
    source : (p,) int, the input polygon each polygon is (or is a triangle of)
    input : the input polygons' own measures, indexed like ``source``
    raw : the arrays as read (:class:`RawPolygons`)
    """

    vertices: np.ndarray
    indices: np.ndarray
    offsets: np.ndarray
    component: np.ndarray
    closed: np.ndarray
    solid: np.ndarray
    void: np.ndarray
    overlap: np.ndarray
    report: MeshReport
    source: np.ndarray
    input: InputPolygons
    raw: RawPolygons | None = None

    @property
    def solid_count(self) -> int:
        """Solids: one per outward closed shell."""
        return int(self.solid.max()) + 1 if len(self.solid) else 0

    @property
    def void_count(self) -> int:
        """Inner shells (voids) of the solids."""
        return int(self.void.sum())

    def shell_order(self) -> np.ndarray:
        """(c,) int: the components in the order the B-rep holds their shells: part by
        part (a solid, or an open shell) in the order of its lowest component, each
        solid's outer shell first, then its voids."""
        comp = np.arange(self.closed.size)
        lead = np.zeros(self.solid_count + 1, dtype=np.int64)  # the last: for open ones
        outer = np.nonzero((self.solid >= 0) & ~self.void)[0]
        lead[self.solid[outer]] = outer
        part = np.where(self.solid >= 0, lead[self.solid], comp)
        return np.lexsort((comp, self.void, part))

    @property
    def polygon_count(self) -> int:
        return len(self.offsets) - 1

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float bounding box of the used vertices."""
        used = self.vertices[np.unique(self.indices)]
        return np.array([used.min(axis=0), used.max(axis=0)])

    @property
    def diagonal(self) -> float:
        b = self.bounds
        return float(np.linalg.norm(b[1] - b[0]))

    def triangles(self) -> np.ndarray:
        """(t, 3) int: a fan triangulation of every polygon (they are convex)."""
        return pg.fan_triangles(self.indices, self.offsets)[0]
