"""A STEP part's colours, read with its names and given to the deformed part's solids and
faces (docs/design.md, "CAD parts").

Open CASCADE's document reader puts a STEP file's colours (``STYLED_ITEM``) on the
labels of its document: on a part's own label (its whole shape), on a part's sub-shape
labels (a solid of a part that holds several, a face) and on a component (one
instance of a part in an assembly). :func:`read_colours` walks the document's tree from
its free shapes, carrying each instance's placement, and turns every colour into one
of the part's solids or faces in the numbering of the whole shape as read
(``TopExp::MapShapes`` order, :func:`.inspection.shape_map`): a colour on a compound or
shell goes to the solids it holds (its faces, where it holds none). The more specific
colour wins: an instance's over its part's own, a sub-shape's over either, a face's
over its solid's, an inner instance's over an outer one's. Those indices are
pure data (:class:`Colours`); the converter moves them to the deformed part's
numbering (a face split along knot planes gives its colour to every piece), and
:func:`paint` sets them on the document the result is written from. Curve colours
(of edges) are not carried.

Owns: reading and setting colours. Layer ``occ_impl``: may import base, ``occ_impl`` and OCP.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from OCP.Quantity import Quantity_Color, Quantity_ColorRGBA, Quantity_TypeOfColor
from OCP.TDF import TDF_Label, TDF_LabelSequence
from OCP.TDocStd import TDocStd_Document
from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS_Shape
from OCP.XCAFDoc import XCAFDoc_ColorTool, XCAFDoc_ColorType, XCAFDoc_DocumentTool, XCAFDoc_ShapeTool

from .inspection import shape_map


class ColourKind(Enum):
    """What a colour is for (``XCAFDoc_ColorType``): the surfaces, or every kind."""

    SURFACE = "surface"
    GENERIC = "generic"

    @property
    def occ(self) -> XCAFDoc_ColorType:
        return {"surface": XCAFDoc_ColorType.XCAFDoc_ColorSurf, "generic": XCAFDoc_ColorType.XCAFDoc_ColorGen}[
            self.value
        ]


@dataclass(frozen=True, kw_only=True)
class Colour:
    """An RGB colour (linear RGB as Open CASCADE holds it, each in [0, 1]), its alpha
    (1 opaque) and what it is for."""

    rgb: tuple[float, float, float]
    alpha: float = 1.0
    kind: ColourKind = ColourKind.SURFACE


@dataclass(frozen=True, kw_only=True)
class Colours:
    """The colours of a shape's solids and faces, by their 1-based index in the
    shape's ``TopExp::MapShapes`` order (:func:`.inspection.shape_map`)."""

    solids: dict[int, Colour] = field(default_factory=dict)
    faces: dict[int, Colour] = field(default_factory=dict)

    def __bool__(self) -> bool:
        return bool(self.solids or self.faces)

    def moved(self, solid_origins: list[int], face_origins: list[int]) -> Colours:
        """These colours on another shape whose solid ``i`` and face ``j`` (1-based) are
        the images of this one's solid ``solid_origins[i - 1]`` and face
        ``face_origins[j - 1]``."""
        return Colours(
            solids={i: self.solids[k] for i, k in enumerate(solid_origins, 1) if k in self.solids},
            faces={j: self.faces[k] for j, k in enumerate(face_origins, 1) if k in self.faces},
        )


def _label_colour(label: TDF_Label) -> Colour | None:
    for kind in ColourKind:
        rgba = Quantity_ColorRGBA()
        if XCAFDoc_ColorTool.GetColor_s(label, kind.occ, rgba):
            rgb = rgba.GetRGB()
            return Colour(rgb=(rgb.Red(), rgb.Green(), rgb.Blue()), alpha=float(rgba.Alpha()), kind=kind)
    return None


class _Reading:
    """The walk of :func:`read_colours`: the whole shape's solid and face maps and the
    colours found, most specific last."""

    def __init__(self, shape: TopoDS_Shape):
        self.solid_map = shape_map(shape, TopAbs_SOLID)
        self.face_map = shape_map(shape, TopAbs_FACE)
        self.colours = Colours()

    def give(self, shape: TopoDS_Shape, colour: Colour) -> None:
        """Give ``colour`` to ``shape`` (placed as in the whole shape): to its solids,
        or, where it holds none, to its faces."""
        kind = TopAbs_FACE if shape.ShapeType() == TopAbs_FACE else TopAbs_SOLID
        held = shape_map(shape, kind)
        if kind == TopAbs_SOLID and held.Extent() == 0:
            kind, held = TopAbs_FACE, shape_map(shape, TopAbs_FACE)
        if kind == TopAbs_SOLID:
            whole, out = self.solid_map, self.colours.solids
        else:
            whole, out = self.face_map, self.colours.faces
        for i in range(1, held.Extent() + 1):
            index = whole.FindIndex(held.FindKey(i))
            if index:
                out[index] = colour

    def walk(self, label: TDF_Label, place: TopLoc_Location, instance: Colour | None = None) -> None:
        """The colours of ``label`` (a part or assembly, placed by ``place``), least
        specific first so that the more specific overwrite them: the instance's colour
        ``instance`` (over the part's own) or the part's own, on its whole shape; its
        sub-shapes'; its components', each walked with its instance's colour."""
        own = instance if instance is not None else _label_colour(label)
        if own is not None:
            self.give(XCAFDoc_ShapeTool.GetShape_s(label).Moved(place), own)
        subs = TDF_LabelSequence()
        XCAFDoc_ShapeTool.GetSubShapes_s(label, subs)
        for i in range(1, subs.Length() + 1):
            colour = _label_colour(subs.Value(i))
            if colour is not None:
                self.give(XCAFDoc_ShapeTool.GetShape_s(subs.Value(i)).Moved(place), colour)
        if not XCAFDoc_ShapeTool.IsAssembly_s(label):
            return
        components = TDF_LabelSequence()
        XCAFDoc_ShapeTool.GetComponents_s(label, components, False)
        for i in range(1, components.Length() + 1):
            component, part = components.Value(i), TDF_Label()
            if XCAFDoc_ShapeTool.GetReferredShape_s(component, part):
                at = place.Multiplied(XCAFDoc_ShapeTool.GetLocation_s(component))
                self.walk(part, at, _label_colour(component))


def read_colours(free: list[TDF_Label], shape: TopoDS_Shape) -> Colours:
    """The colours a document read from a STEP file holds, from its free shapes'
    labels ``free``, on ``shape``'s solids and faces (``shape``: the free shape, or
    the compound of them in that order). A colour on a shape that is not in ``shape`` is dropped."""
    reading = _Reading(shape)
    for label in free:
        reading.walk(label, TopLoc_Location())
    return reading.colours


def paint(doc: TDocStd_Document, shape: TopoDS_Shape, colours: Colours) -> int:
    """Set ``colours`` (in ``shape``'s numbering) on the document ``doc`` holds
    ``shape`` in; the number set (a shape the document does not hold is skipped)."""
    tool = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    done = 0
    for kind, table in ((TopAbs_SOLID, colours.solids), (TopAbs_FACE, colours.faces)):
        if not table:
            continue
        shapes = shape_map(shape, kind)
        for index, colour in sorted(table.items()):
            rgb = Quantity_Color(*colour.rgb, Quantity_TypeOfColor.Quantity_TOC_RGB)
            done += bool(tool.SetColor(shapes.FindKey(index), Quantity_ColorRGBA(rgb, colour.alpha), colour.kind.occ))
    return done
