"""Every case the benchmarks measure, in one place: meshes, lattices, deformations, repeats.

Each section has one frozen dataclass of cases and two instances of it, the full run's
and ``--quick``'s, gathered in :data:`FULL` and :data:`QUICK` (a :class:`Plan` each).
A section's ``repeat`` is None where it follows ``--repeat`` (default :attr:`Plan.repeat`:
5, quick 3) and a number where the section fixes its own. Meshes are named as
:func:`bench.common.mesh_path` resolves them: ``samples/...`` in this checkout, any other
name ``../shared/meshes/NAME.obj``; a mesh that is absent is skipped.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, replace

import numpy as np

from ffd2step.app.edits import noise, twist
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.mesh.polygon_mesh import PolygonMesh

Triple = tuple[int, int, int]

#: Points sampled by the read-back check of every written file (the library's default).
CHECK_SAMPLES = 2000
#: Points sampled on the mesh for a method's deviation from the exact deformation.
DEVIATION_SAMPLES = 3000


def x(values: Iterable[int]) -> str:
    """``(6, 8, 6)`` -> ``"6x8x6"``, as the tables write lattice sizes."""
    return "x".join(map(str, values))


@dataclass(frozen=True)
class Deformation:
    """Moves of a lattice's control points: a twist about ``axis`` (0 at the box's
    minimum, ``twist`` degrees at its maximum), then a uniform random offset of up to
    ``noise`` of the diagonal per coordinate (``seed``); a zero leaves that one out."""

    twist: float = 0.0
    noise: float = 0.0
    axis: int = 2
    seed: int = 1

    def apply(self, cp: np.ndarray, box: np.ndarray) -> np.ndarray:
        """The moved control points (a new array)."""
        if self.twist:
            cp = twist(cp, box, self.axis, self.twist)
        if self.noise:
            cp = noise(cp, box, self.noise, self.seed)
        return cp

    @property
    def label(self) -> str:
        """Short, as in the tables: "twist 90", "noise 0.05", "twist 30 + noise 0.01"."""
        parts = ([f"twist {self.twist:g}"] if self.twist else []) + ([f"noise {self.noise:g}"] if self.noise else [])
        return " + ".join(parts) or "none"

    def describe(self) -> str:
        """In words: "twisted 30 degrees about z plus noise 0.01"."""
        parts = [f"twisted {self.twist:g} degrees about {'xyz'[self.axis]}"] if self.twist else []
        parts += [f"noise {self.noise:g}"] if self.noise else []
        return " plus ".join(parts) or "undeformed"

    def cli_args(self) -> list[str]:
        """The same moves as ``ffd2step convert`` options."""
        out = ["--twist", f"{'xyz'[self.axis]}:{self.twist:g}"] if self.twist else []
        return out + (["--noise", f"{self.noise:g}:{self.seed}"] if self.noise else [])


#: The deformation of every lattice unless a section says otherwise.
TWIST_NOISE = Deformation(twist=30.0, noise=0.01)


@dataclass(frozen=True)
class LatticeCase:
    """The identity lattice of ``degree`` and ``counts`` control points over a mesh's box, then deformed."""

    degree: Triple = (2, 2, 2)
    counts: Triple = (6, 6, 6)
    deformation: Deformation = TWIST_NOISE

    def build(self, mesh: PolygonMesh) -> Lattice:
        """This lattice over ``mesh``'s bounds."""
        lat = identity_lattice(mesh.bounds, self.degree, self.counts)
        return Lattice(lat.degree, lat.knots, self.deformation.apply(lat.control_points, lat.box))

    def with_size(self, degree: Triple | None = None, counts: Triple | None = None) -> LatticeCase:
        """The same deformation on another degree or number of control points."""
        return replace(self, degree=degree or self.degree, counts=counts or self.counts)

    def describe(self) -> str:
        return f"degree {x(self.degree)}, {x(self.counts)} control points, {self.deformation.describe()}"

    def __str__(self) -> str:
        return f"degree {x(self.degree)}, {x(self.counts)}, {self.deformation.label}"


#: The lattice of every section unless it says otherwise.
LATTICE = LatticeCase()

#: The lattices of the paper's Table 2: (degree, control points).
TABLE2: tuple[tuple[Triple, Triple], ...] = (
    ((2, 2, 2), (4, 4, 4)),
    ((2, 2, 2), (6, 8, 6)),
    ((2, 2, 2), (6, 9, 3)),
    ((2, 2, 2), (6, 5, 6)),
    ((2, 2, 2), (7, 3, 6)),
    ((2, 2, 1), (4, 4, 2)),
    ((2, 2, 1), (5, 5, 2)),
)
#: The Table 2 lattice of the README's summary and of the methods' time-per-stage table.
SUMMARY_CONFIG: tuple[Triple, Triple] = ((2, 2, 2), (6, 8, 6))
#: The README summary's meshes, in its order.
README_MESHES = ("samples/bracket.obj", "fandisk", "rocker-arm", "cow")


@dataclass(frozen=True)
class CoreCases:
    """Core throughput: the per-box and the region mode's core on each mesh."""

    meshes: tuple[str, ...]
    lattice: LatticeCase = LATTICE
    repeat: int | None = None


@dataclass(frozen=True)
class ConversionCases:
    """Conversion cost per face: whole meshes, then connected patches of ``subsets_of``
    of ``subset_sizes`` polygons (None: the whole mesh), labelled ``LABEL[:N]``. Each run
    converts twice (ours, and OCCT's own round trip of the same shape); meshes above
    ``once_above`` polygons (hundreds of MB of STEP) are run once."""

    meshes: tuple[str, ...]
    subset_sizes: tuple[int | None, ...]
    repeat: int
    subsets_of: str = "stanford-bunny"
    subset_label: str = "bunny"
    once_above: int = 25000
    lattice: LatticeCase = LATTICE
    check_samples: int = CHECK_SAMPLES


@dataclass(frozen=True)
class PatchCases:
    """Patch modes: each (mesh, control points) through both modes, with FreeCAD's read time."""

    cases: tuple[tuple[str, Triple], ...]
    lattice: LatticeCase = LATTICE
    freecad: bool = True
    repeat: int = 1
    check_samples: int = CHECK_SAMPLES
    deviation_samples: int = DEVIATION_SAMPLES


@dataclass(frozen=True)
class MethodCases:
    """The exact method against the baselines, each mesh on each (degree, control points).
    The uniform baseline is written as STEP up to ``uniform_step_max`` polygons, and its
    deviation measured at each of ``levels``."""

    meshes: tuple[str, ...]
    configs: tuple[tuple[Triple, Triple], ...] = TABLE2
    deformation: Deformation = TWIST_NOISE
    levels: tuple[int, ...] = (1, 2, 3)
    uniform_step_max: int = 6000
    repeat: int = 1
    check_samples: int = CHECK_SAMPLES
    deviation_samples: int = DEVIATION_SAMPLES

    def lattices(self) -> list[LatticeCase]:
        return [LatticeCase(degree, counts, self.deformation) for degree, counts in self.configs]


@dataclass(frozen=True)
class LargeCases:
    """Large meshes end to end through ``ffd2step convert``, one process each (degree:
    the command's default, 2 2 2, as in :data:`LATTICE`)."""

    meshes: tuple[str, ...]
    lattice: LatticeCase = LATTICE
    repeat: int = 1

    def cli_args(self) -> list[str]:
        """The lattice as ``ffd2step convert`` options."""
        return ["--points", *map(str, self.lattice.counts), *self.lattice.deformation.cli_args()]


@dataclass(frozen=True)
class FreeCADCases:
    """FreeCAD reading the default conversion of each mesh."""

    meshes: tuple[str, ...]
    lattice: LatticeCase = LATTICE
    repeat: int = 1


@dataclass(frozen=True)
class MeasureCases:
    """Area and volume of ``patches``-mode files under each of ``deformations`` of one
    small lattice, strong ones: every control point moved up to 0.05 of the diagonal,
    or a quarter turn about z."""

    meshes: tuple[str, ...]
    degree: Triple = (2, 2, 2)
    counts: Triple = (4, 5, 4)
    deformations: tuple[Deformation, ...] = (Deformation(noise=0.05), Deformation(twist=90.0))
    patches: str = "region"

    def lattices(self) -> list[LatticeCase]:
        return [LatticeCase(self.degree, self.counts, d) for d in self.deformations]


@dataclass(frozen=True)
class PartsCases:
    """Real parts (``../shared/parts/voron-0/*.stl``, all of them where ``parts`` is
    empty, else those stems) under each of ``lattices``: (label, ``convert`` options);
    FreeCAD's check(True) on the files of ``freecad`` under the first, the identity."""

    parts: tuple[str, ...] = ()
    lattices: tuple[tuple[str, tuple[str, ...]], ...] = (
        ("identity", ()),
        ("twist + bend", ("--twist", "z:30", "--bend", "x:20")),
    )
    freecad: tuple[str, ...] = (
        "Electronics_PSU_Cover_x1",
        "Panel_Mounting_Front_Top_Left_Clip_x1",
        "Toolheads_Hotend_Mounts_Fan_Saver_FS_Hotend_Mount_Drop_Effect_XG",
    )


@dataclass(frozen=True)
class CadCases:
    """CAD parts (``../shared/parts/voron-0/step/*.step``, all of them where ``parts`` is
    empty, else those stems) under ``convert`` with ``args`` and the CAD default lattice;
    ``stl``: the parts' STL exports (STEP stem -> STL stem), run beside them under the
    same lattice; FreeCAD's check(True) on the results of ``freecad``."""

    parts: tuple[str, ...] = ()
    args: tuple[str, ...] = ("--twist", "z:30", "--bend", "x:20")
    stl: dict[str, str] = field(
        default_factory=lambda: {
            "Hotend_Mount_Dragon": "Toolheads_Hotend_Mounts_Standard_Hotend_Mount_Dragon",
            "FS_Hotend_Mount_Drop_Effect_XG": "Toolheads_Hotend_Mounts_Fan_Saver_FS_Hotend_Mount_Drop_Effect_XG",
        }
    )
    freecad: tuple[str, ...] = (
        "Hotend_Mount_Dragon",
        "Hotend_Mount_Dragonfly_BMS_7_FINS",
        "Hotend_Mount_Drop_Effect_XG",
    )


#: The meshes of the methods section: the samples and the public meshes (beetle-alt and
#: stanford-bunny: see "large").
METHOD_MESHES = (
    "samples/cube.stl",
    "samples/bracket.obj",
    "samples/sphere.stl",
    "fandisk",
    "rocker-arm",
    "cow",
    "homer",
    "spot",
    "teapot",
    "suzanne",
    "beetle",
    "woody",
)
CORE_MESHES = ("samples/sphere.stl", "cow", "fandisk", "rocker-arm")
LARGE_MESHES = ("beetle-alt", "stanford-bunny")
PATCH_MESHES = tuple((m, c) for m in ("fandisk", "rocker-arm") for c in ((6, 6, 6), (6, 8, 6))) + (
    ("samples/bracket.obj", (6, 6, 6)),
)
MEASURE_MESHES = ("samples/bracket.obj", "fandisk", "rocker-arm", "cow")


@dataclass(frozen=True)
class Plan:
    """The cases of every section for one kind of run; a field per section name."""

    repeat: int
    core: CoreCases
    conversion: ConversionCases
    patches: PatchCases
    methods: MethodCases
    large: LargeCases
    freecad: FreeCADCases
    measures: MeasureCases
    parts: PartsCases = PartsCases()
    cad: CadCases = CadCases()
    #: ``--readme-rows``: the methods section on the README summary's rows only.
    readme_rows: MethodCases = MethodCases(README_MESHES, configs=(SUMMARY_CONFIG,))


FULL = Plan(
    repeat=5,
    core=CoreCases(CORE_MESHES + LARGE_MESHES),
    conversion=ConversionCases(("cow", "fandisk", "rocker-arm"), subset_sizes=(1000, 5000, 20000, None), repeat=3),
    patches=PatchCases(PATCH_MESHES),
    methods=MethodCases(METHOD_MESHES),
    large=LargeCases(LARGE_MESHES),
    freecad=FreeCADCases(("cow", "fandisk", "homer", "rocker-arm")),
    measures=MeasureCases(MEASURE_MESHES),
)

QUICK = Plan(
    repeat=3,
    core=CoreCases(CORE_MESHES),
    conversion=ConversionCases(("cow", "fandisk"), subset_sizes=(1000, 5000), repeat=2),
    patches=PatchCases(PATCH_MESHES[:1] + PATCH_MESHES[-1:]),
    methods=MethodCases(METHOD_MESHES[:4], configs=TABLE2[:2]),
    large=LargeCases(()),
    freecad=FreeCADCases(("cow",)),
    measures=MeasureCases(MEASURE_MESHES[:2]),
    parts=PartsCases(
        parts=("Electronics_PSU_Cover_x1", "Panel_Mounting_Front_Top_Left_Clip_x1", "Tools_MGN7_Rail_Guide_x2"),
        freecad=("Panel_Mounting_Front_Top_Left_Clip_x1",),
    ),
    cad=CadCases(parts=("Hotend_Mount_Dragonfly_BMS_7_FINS",), freecad=("Hotend_Mount_Dragonfly_BMS_7_FINS",)),
)


def plan(quick: bool) -> Plan:
    """The cases of a full run, or of ``--quick``'s."""
    return QUICK if quick else FULL
