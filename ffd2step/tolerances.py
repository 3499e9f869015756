"""Every tolerance ffd2step uses, in one place.

Relative tolerances are fractions of the mesh bounding-box diagonal unless said
otherwise; absolute ones are in model units. See docs/design.md, sections
"Tolerances" and "Open CASCADE facts", for where the numbers come from.
"""

from __future__ import annotations

from dataclasses import dataclass

#: OCCT's Precision::Confusion, in model units: the smallest distance Open CASCADE
#: tells apart. Edges shorter than a safe multiple of it collapse on STEP reload.
OCC_CONFUSION = 1e-7

#: A vertex closer than this (relative) to a knot plane counts as on it
#: (docs/design.md, Tolerances).
SNAP_REL = 1e-9
#: ... and never closer than this many OCC_CONFUSION, so no edge the cutting makes is
#: shorter than OCCT can hold.
SNAP_ABS_FACTOR = 10.0

#: A point within this many snap distances of a knot plane (along its axis) counts as
#: on it, unmoved: wider than the snap distance, so that no crossing point of an edge
#: from it lies closer to it than that (docs/design.md, "Tolerances").
PLANE_BAND_FACTOR = 3.0
#: ... but at a C^0 knot plane only as far as puts a point off its true image by at
#: most this (model units; docs/design.md, "Tolerances").
KINK_ERROR = 0.5 * OCC_CONFUSION
#: The shortest edge (world) the cut and cleaning leave, in OCC_CONFUSION: Open
#: CASCADE's reader collapses edges under about one confusion, so the ends of
#: shorter ones are joined (``polygons.join_short_edges``); no C^0 plane's band is
#: narrower (docs/design.md, "Tolerances", where the value is measured).
WELD_FLOOR_FACTOR = 1.5
#: ... that length (world, model units): the weld's, and cleaning's, which runs before
#: any lattice (``RunTolerances.weld`` is the same length).
WELD_LENGTH = WELD_FLOOR_FACTOR * OCC_CONFUSION

#: A face's parameter rectangle is at least this many OCC_CONFUSION long along each
#: side in the world (``faces.widen_thin_rectangles``): Open CASCADE's reader makes
#: a surface thinner than its precision periodic (docs/design.md, "Open CASCADE
#: facts"); the margin covers a lattice that shrinks the rectangle's image.
THIN_RECTANGLE_FACTOR = 100.0

#: Where the faces on a point take values farther apart than this there (relative),
#: its B-rep vertex goes between them (``edges.point_images``); never less than the
#: rounding of the coordinates (:func:`rounding`).
IMAGE_SPREAD_REL = 1e-12

#: Far from the origin every coordinate carries a rounding of up to half its spacing
#: (``np.spacing(1e6)`` is 1.2e-10), whatever the part's size: two values closer
#: than this many spacings of their magnitude are the same point up to that
#: rounding (docs/design.md, "Placement"). A tolerance relative to the part's size
#: that would fall below it is raised to it (:func:`rounding`): 8 covers the few
#: roundings one evaluation adds (measured: 3 to 4 spacings at 1e6).
ROUNDING_SPACINGS = 8.0


def rounding(points) -> float:
    """The distance that is rounding at the magnitude of ``points`` (any shape):
    ``ROUNDING_SPACINGS`` spacings of the largest coordinate."""
    import numpy as np  # here: the command line's help imports this module's constants

    m = float(np.max(np.abs(points))) if np.size(points) else 0.0
    return ROUNDING_SPACINGS * float(np.spacing(m))


#: A polygon whose area is below this (relative to diagonal squared) is degenerate.
AREA_REL = 1e-14

#: Points this close (relative to the largest coordinate magnitude X of the mesh)
#: coincide for the mesh's topology: a vertex this close to the inside of an edge is on
#: it (a T-junction, ``junctions.repair_t_junctions``), and two faces at an edge this
#: close to one another there are one face two bodies share (``shells.radial_pairs``).
#: Binary STL stores float32: each coordinate is rounded by up to 2^-24 of its
#: magnitude, so a point on a segment before rounding is within 2 * sqrt(3) * 2^-24 X
#: (the point's error plus the segment's) of it after, under 2^-22 X (2.4e-7 X; 9.5e-5
#: at 400 mm, where float32 coordinates are 3.05e-5 apart).
COINCIDENT_REL = 2.0**-22

#: A piece a join of the weld would leave with three distinct corners and less than
#: this share of its area has folded onto a line: that join is not made
#: (``cutting._apex_of_clusters``).
FOLDED_AREA_SHARE = 1e-6

#: Coplanarity of two polygons (docs/design.md, Tolerances; replacing the paper's Sect. 3.3.2
#: thresholds eps_n = 2.2e-8 on n1.n2 - 1 and eps_d = 1.1e-6): normals compared by
#: angle, |n1 x n2| below this ...
COPLANAR_ANGLE = 1e-9
#: ... and every vertex within this (relative) of the other polygon's plane; a cut
#: point farther off its region's plane was moved by the weld (``faces.make_faces``).
COPLANAR_OFFSET_REL = 1e-9

#: A polygon with more than three vertices is kept whole only if all its vertices
#: are within this (relative) of its plane; otherwise it is triangulated.
PLANAR_REL = 1e-9

#: Components of unit vectors below this are exactly zero (frames, Table 1 rows).
UNIT_ZERO = 1e-13

#: Skew frames (docs/design.md, Skew frames) are used only while |n_l| is at least this; the
#: parallelogram's area factor is |n_l|, so smaller means long and thin.
SKEW_LIMIT = 0.25

#: Interior knots of a B-spline surface or curve (region mode), in its [0, 1]
#: parameter: crossings of different knot planes closer than this are one knot,
#: and a crossing this close to an end is that end.
KNOT_MERGE = 1e-9

#: Round-trip checks (docs/design.md, Verification): area and volume of the reloaded shape against the
#: in-memory one, and sampled points against the lattice (relative to diagonal).
CHECK_MEASURE_REL = 1e-9
CHECK_POINT_REL = 1e-7

#: The input area invariant: the area a planar region's faces enclose in its plane
#: may differ from its input polygons' Newell area by this (relative), beyond what
#: joining the ends of short edges can change (perimeter times the snap distance).
INPUT_AREA_REL = 1e-9

#: The input area invariant's planes (``planes.py``): input polygons whose unit normals
#: and offsets (relative to the diagonal) differ by less than about this are one plane.
#: It is 1000 times the pipeline's coplanarity (COPLANAR_ANGLE, COPLANAR_OFFSET_REL), so
#: every region the pipeline makes, chains of polygons included, falls in one cluster;
#: above the noise of float32 STL coordinates (6e-8 relative: the normals of coplanar
#: triangles of ordinary size differ by 1e-8 to 1e-7, slivers' by more, and those are
#: then planes of their own with faces of their own); and above the error of a face's
#: plane recovered through the lattice's inverse (about 1e-12 of the diagonal over the
#: face's extent). Distinct planes of a model are farther apart: a facet of a
#: tessellated curve turns by 1e-4 or more.
PLANE_CLUSTER_REL = 1e-6
#: A face's pre-image points lie on an input plane within this many cells of
#: PLANE_CLUSTER_REL over the diagonal: the face's cell may hold its plane up to a
#: cell's width (in normal and in offset) from the largest polygon's, whose plane is
#: the cell's, and a neighbouring cell's plane is one more cell away.
PLANE_MATCH_FACTOR = 4.0
#: The lattice's inverse (``preimage.py``) has found a point when R there is within
#: this of it, relative to the box diagonal plus the control points' magnitude (R's
#: rounding grows with that): Newton's iteration reaches 1e-15 where it converges.
INVERSE_RESIDUAL_REL = 1e-12

#: A face's three points (``verify.three_points``) lie on one line, and give it no
#: plane, where their triangle's height is below this times its base (in (u, v)):
#: rounding, not a face; the thinnest faces (100 confusions wide, a few units long)
#: are 1e-5 of their length.
FACE_POINTS_COLLINEAR = 1e-12
#: A sampled point's (u, v) on a face, from the face's pre-image plane, counts as in
#: the box of the face's boundary points within this (relative to their magnitude):
#: a hint only, which the point search then evaluates and classifies.
HINT_UV_SLACK = 1e-9

#: The point check's search, for points not on the face the core put them on: at
#: most this many surface projections per sampled point, so that no shape (however
#: degenerate) makes the check run without end; points left over count as off.
CHECK_PROJECTIONS_PER_POINT = 20

#: A face collapses where the lattice shrinks its area element below this fraction of
#: the median over the mesh (a taper to 0, coincident control points): no B-rep face
#: can carry a surface without area there (``docs/design.md``, "Folds and collapses").
COLLAPSE_REL = 1e-9

#: A mesh vertex may stick out of the lattice's parameter box by this (relative)
#: and is then clamped onto it; further out is an error.
BOX_SLACK_REL = 1e-12

#: A range asked of a CAD B-spline may pass its domain by this share of it (rounding:
#: Open CASCADE's splitter makes pcurves whose knots start 1e-15 inside their edge's
#: range) and is then the domain (``cad.extraction.bezier_pieces``).
DOMAIN_SLACK_REL = 1e-12


def coincident_distance(magnitude: float) -> float:
    """The distance under which points coincide for the topology of a mesh whose
    largest coordinate magnitude is ``magnitude`` (see ``COINCIDENT_REL``)."""
    return COINCIDENT_REL * magnitude


def snap_distance(diagonal: float) -> float:
    """The knot-plane snap distance for a mesh of the given bounding-box diagonal."""
    return max(SNAP_REL * diagonal, SNAP_ABS_FACTOR * OCC_CONFUSION)


#: A lattice frame's axes (3, 3) are singular when their smallest singular value is
#: below this fraction of their largest (``ffd2step/frame.py``).
FRAME_SINGULAR_REL = 1e-12

#: A frame's axes count as orthonormal (a rotated box, writable as PyGeM's rotation
#: angles) while max |A A^T - I| is at most this.
FRAME_ORTHONORMAL = 1e-10

#: A PyGeM displacement (a fraction of its box length) below this is written as 0: the
#: rounding of a control point at its undisplaced place (``ffd2step/pygem.py``).
PRM_DISPLACEMENT_ZERO = 1e-14

#: A control point is at its identity place (where the identity lattice of the same
#: knots puts it) within this fraction of the box diagonal, or the rounding of its
#: coordinates (:func:`rounding`) far from the origin: a box face the mesh crosses
#: must have its whole layer there, or the model would tear.
BOX_FACE_IDENTITY_REL = 1e-12

# CAD parts (docs/design.md, "CAD parts"): relative to the part's diagonal unless said
# otherwise.

#: A box coordinate counts as independent of a parameter, and a weight as a product
#: of one factor per parameter or as constant, where the variation is below this
#: fraction of the terms it is computed from: 64 units of rounding, so that only
#: what is equal up to the rounding of one affine map is taken as equal (an
#: axis-aligned plane's coordinate along its normal, a cylinder's along its axis);
#: the composed patch is then off by as much, the rounding it has anyway.
DEPENDENCE_REL = 64 * 2.0**-52

#: A fitted pcurve (one no exact rule maps, ``pcurves.fit``) is within this fraction
#: of the part's diagonal of the exact trimming curve on the deformed surface: a
#: hundredth of the point check's 1e-9, so that fitting costs the check nothing.
FIT_REL = 1e-11

#: A face's deformed surface covers its parameter range and this fraction more on
#: each side, where the input's surface is unbounded there (a plane, a cylinder's
#: axis): the pcurves' bounds are boxes around them, not exact (``BRepTools::UVBounds``).
PAD_REL = 0.01

#: Where a face's angle break is crossed this close (relative to the edge's range) to
#: one of the edge's own breaks, the two are one break of a Möbius pcurve
#: (``pcurves.mobius_line``; Open CASCADE refuses knots a rounding apart): the piece
#: beside it then runs past the face's break by as much, and the map there is C^1,
#: so the pcurve is off by (jump of t'') delta^2 / 2, below 1e-18 of the range squared.
BREAK_MERGE_REL = 1e-9

#: An edge of the deformed part keeps the input's tolerance unless its 3-D curve and a
#: pcurve are measured farther apart (at this many parameters, twice BRepCheck's 23
#: and more) than that: the input's own gap, which the lattice stretches by up to its
#: Jacobian's norm. Its tolerance is then this many times the gap measured, a margin
#: for the maxima between the samples (and a vertex's, where its edges end farther).
TOLERANCE_SAMPLES = 47
TOLERANCE_MARGIN = 1.2

#: A deformed edge's gap between its curve and a pcurve may be at most the lattice's
#: Lipschitz bound times the input's gap there, measured the same way, times this:
#: the two are sampled at different parameters where a conic is reparametrized, and
#: the sampled maximum of the input's can be that much below its true one (measured:
#: 1.00013 on the shared Voron parts at the identity) ...
GAP_MARGIN = 1.05
#: ... plus twice the fit's tolerance and this fraction of the diagonal, the rounding
#: of composition and evaluation at high degree.
GAP_FLOOR_REL = 1e-12

#: A composed curve or surface is written with each interior knot at the multiplicity
#: its homogeneous continuity allows (``extraction.smooth_bspline``: degree minus the
#: continuity, so that Open CASCADE's ``Continuity`` is C1 or better) where the
#: B-spline of that knot vector reproduces the pieces' poles within this fraction of
#: their largest coordinate; elsewhere the knot keeps the multiplicity of the degree.
#: Rounding of the composition is some 1e-16 of it.
KNOT_REMOVAL_REL = 1e-12

#: A face (or edge) of a CAD part counts as inside a knot box where its bounding box
#: reaches past the box's knot planes by at most this: it is then composed with that
#: box's polynomial, which leaves the lattice's there by the derivative's jump at the
#: plane times the overlap (C^0 planes), within the point check's 1e-9; the bounding
#: box is a box around the face, so the face itself reaches less far.
KNOT_BOX_REL = 1e-9

#: The read-back check of a CAD part: points sampled on the input's faces, mapped by
#: the lattice, lie within this (relative to the part's diagonal) of the faces of the
#: file read back (docs/design.md, "CAD parts": measured 1.8e-14 on the shared parts).
CAD_POINT_REL = 1e-9


@dataclass(frozen=True, kw_only=True)
class RunTolerances:
    """The lengths one run uses, derived once from the mesh's diagonal and the lattice
    frame's smallest scale (:meth:`of`) and passed to the stages (docs/design.md,
    "Tolerances"). World lengths are in model units; local lengths are in the lattice's
    local coordinates, where the core cuts: each is its world length divided by
    ``min_scale``, so that no local length is shorter in the world.

    diagonal : world, the mesh's bounding-box diagonal
    min_scale : the frame's axes' smallest singular value (1 for a rotated box)
    snap : world, :func:`snap_distance` of the diagonal
    weld : world, ``WELD_LENGTH`` (``WELD_FLOOR_FACTOR`` confusions): the shortest edge the weld leaves
    local_diagonal, local_snap : the diagonal and the snap distance, local
    local_weld : local, the weld's length: no C^0 plane's band is narrower
    local_thin_side : local, ``THIN_RECTANGLE_FACTOR`` confusions: the shortest side
        of a face's parameter rectangle
    local_box_slack : local, ``BOX_SLACK_REL`` of the diagonal: how far a vertex may
        stick out of the lattice's box and be clamped onto it
    local_on_plane : local, ``COPLANAR_OFFSET_REL`` of the local diagonal: a cut point
        farther off its region's plane was moved off it
    """

    diagonal: float
    min_scale: float
    snap: float
    weld: float
    local_diagonal: float
    local_snap: float
    local_weld: float
    local_thin_side: float
    local_box_slack: float
    local_on_plane: float

    @classmethod
    def of(cls, diagonal: float, min_scale: float) -> RunTolerances:
        """The tolerances of a run on a mesh of bounding-box diagonal ``diagonal``
        (world) in a lattice whose frame has smallest scale ``min_scale``."""
        weld = WELD_LENGTH
        local_diagonal = diagonal / min_scale
        return cls(
            diagonal=diagonal,
            min_scale=min_scale,
            snap=snap_distance(diagonal),
            weld=weld,
            local_diagonal=local_diagonal,
            local_snap=snap_distance(diagonal) / min_scale,
            local_weld=weld / min_scale,
            local_thin_side=THIN_RECTANGLE_FACTOR * OCC_CONFUSION / min_scale,
            local_box_slack=BOX_SLACK_REL * diagonal / min_scale,
            local_on_plane=COPLANAR_OFFSET_REL * local_diagonal,
        )
