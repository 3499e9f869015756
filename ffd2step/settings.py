"""Every option a user chooses, with its default, once: the enums of the choices
(:class:`Schema`, :class:`Unit`, :class:`FrameKind`, :class:`PatchMode`,
:class:`Method`) and :class:`Settings`, all of a conversion's options. The command
line fills a :class:`Settings` and formats its help's defaults from
:data:`DEFAULTS`; the library takes it, and takes its keyword arguments' defaults
from :data:`DEFAULTS`. Pure Python: importing this needs no Open CASCADE.

Owns: the option enums, :class:`Settings`, :data:`DEFAULTS`. Base layer: imports
nothing of ffd2step.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class Schema(StrEnum):
    """STEP application protocols, by the name users give and the one OCCT takes."""

    AP214 = "AP214"
    AP242 = "AP242"

    @property
    def occ_name(self) -> str:
        return {"AP214": "AP214IS", "AP242": "AP242DIS"}[self.value]


class Unit(StrEnum):
    """Length units: what the mesh's numbers mean, written as the file's unit."""

    MM = "mm"
    M = "m"
    IN = "in"

    @property
    def occ_name(self) -> str:
        return {"mm": "MM", "m": "M", "in": "INCH"}[self.value]

    @property
    def millimetres(self) -> float:
        """The length of one unit in millimetres."""
        return {"mm": 1.0, "m": 1000.0, "in": 25.4}[self.value]


class FrameKind(StrEnum):
    """Surface frames of coplanar groups (:mod:`.surface_frames`): skew (lower degree)
    or the paper's (Table 1)."""

    SKEW = "skew"
    PAPER = "paper"


class PatchMode(StrEnum):
    """How planar regions become surfaces; ``none`` for the baselines, which make
    one flat face per triangle (:mod:`.baselines`)."""

    REGION = "region"
    BOX = "box"
    NONE = "none"


class Method(StrEnum):
    """The exact deformation, or a baseline for comparison (:mod:`.baselines`)."""

    EXACT = "exact"
    VERTEX = "vertex"
    UNIFORM = "uniform"


#: Points sampled on the mesh for the read-back check.
CHECK_SAMPLES = 2000
#: Input polygons from which a verified conversion computes the input's side of its
#: checks in a second process while the file is written and read back (below, the
#: process's start costs more than it saves).
SIDE_CHECKS_FROM = 4000
#: The options of a new lattice's shape, in the order an error names them.
SHAPE_OPTIONS = ("degree", "points", "margin", "rotate", "box")


@dataclass(frozen=True, kw_only=True)
class Settings:
    """Every option of a conversion, with its default (``ffd2step convert``; of
    ``ffd2step lattice``, those of the lattice). The command line fills it with what
    the user gave; the library takes it.

    lattice : a lattice file used as it is, or None for a new lattice over each
        mesh's box (``degree``, ``points``, ``margin``), or over ``box`` = (origin
        (3,), lengths (3,)), rotated by ``rotate`` (PyGeM's angles in degrees,
        :func:`.lattice_setup.make_lattice`), then ``deformations``, pairs (kind,
        text) as :func:`.edits.parse` takes them
    source : a lattice file deformed by ``deformations`` (``ffd2step lattice --from``)
    shaped : which of :data:`SHAPE_OPTIONS` the user gave: a lattice file cannot be
        combined with them
    levels : the subdivisions of ``method`` "uniform"
    verify, samples, allow_folded : read the file back and check it, at ``samples``
        points; accept a lattice that folds the mesh over
    require_solid : fail unless every component is closed and becomes one solid
    approximate : a CAD part's faces and edges whose exact images would be above Open
        CASCADE's degree are fitted to this length (model units) and named in the
        report; None refuses them (docs/design.md, "CAD parts")
    """

    lattice: str | None = None
    source: str | None = None
    degree: tuple[int, int, int] = (2, 2, 2)
    points: tuple[int, int, int] = (4, 4, 4)
    margin: float = 0.0
    rotate: tuple[float, float, float] | None = None
    box: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    deformations: tuple[tuple[str, str], ...] = ()
    shaped: tuple[str, ...] = ()
    frames: FrameKind = FrameKind.SKEW
    patches: PatchMode = PatchMode.REGION
    method: Method = Method.EXACT
    levels: int = 2
    schema: Schema = Schema.AP214
    unit: Unit = Unit.MM
    name: str | None = None
    verify: bool = True
    allow_folded: bool = False
    require_solid: bool = False
    samples: int = CHECK_SAMPLES
    approximate: float | None = None

    def __post_init__(self):
        for name, kind in (
            ("frames", FrameKind),
            ("patches", PatchMode),
            ("method", Method),
            ("schema", Schema),
            ("unit", Unit),
        ):
            object.__setattr__(self, name, kind(getattr(self, name)))
        for name in ("degree", "points", "deformations", "shaped"):
            object.__setattr__(self, name, tuple(getattr(self, name)))


#: The defaults, for what takes an option on its own (the library's keyword
#: arguments, the command line's help).
DEFAULTS = Settings()
