"""A STEP part's product and instance names and assembly structure, read and written again
(docs/design.md, "CAD parts").

A CAD part is read through Open CASCADE's document reader (``STEPCAFControl_Reader``),
which names the products; their names and which compounds are assemblies become a
:class:`PartNames` tree, parallel to the shape's tree of compounds (its children in
``TopoDS_Iterator`` order). The deformed part is rebuilt in the same tree, so the
writer can give every product of the result its input's name: it builds a document
of the deformed shapes in the input's structure and writes it with the document
writer. The lattice deforms every instance of a repeated part differently, so each
instance becomes a part of its own, named as the input's.

Its colours are read and set with the names (:mod:`.styles`).

Owns: reading a STEP part with its names; the document a named result is written
from. Layer ``occ_impl``: may import base, ``occ_impl`` and OCP.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace

from OCP.BRep import BRep_Builder
from OCP.STEPCAFControl import STEPCAFControl_Reader
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDataStd import TDataStd_Name
from OCP.TDF import TDF_Label, TDF_LabelSequence
from OCP.TDocStd import TDocStd_Document
from OCP.TopAbs import TopAbs_COMPOUND
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS_Compound, TopoDS_Iterator, TopoDS_Shape
from OCP.XCAFDoc import XCAFDoc_DocumentTool, XCAFDoc_ShapeTool

from ..errors import InputError, OccError
from .styles import Colours, paint, read_colours


@dataclass(frozen=True, kw_only=True)
class PartNames:
    """The name of one node of a part's tree of compounds, and its children's.

    name : the product's name, or None where the node is no product of its own (a
        solid inside a part, the compound of several free parts)
    assembly : the node is an assembly of the children (else one part)
    children : one entry per child of the node's compound (empty for a part)
    instance : the name of the node's placement in its assembly (STEP's
        ``NEXT_ASSEMBLY_USAGE_OCCURRENCE``), where it has one
    """

    name: str | None
    assembly: bool = False
    children: tuple[PartNames, ...] = ()
    instance: str | None = None

    def names(self) -> list[str]:
        """Every product name in the tree, depth first."""
        own = [] if self.name is None else [self.name]
        return own + [n for child in self.children for n in child.names()]


def _document() -> TDocStd_Document:
    return TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))


def _name(label: TDF_Label) -> str | None:
    attr = TDataStd_Name()
    if not label.FindAttribute(TDataStd_Name.GetID_s(), attr):
        return None
    return attr.Get().ToExtString()


def _children(shape: TopoDS_Shape) -> list[TopoDS_Shape]:
    out, it = [], TopoDS_Iterator(shape, False, True)
    while it.More():
        out.append(it.Value())
        it.Next()
    return out


def _tree(tool: XCAFDoc_ShapeTool, shape: TopoDS_Shape) -> PartNames:
    """The names of ``shape``'s node and, for an assembly, of its children's."""
    label = TDF_Label()
    if not tool.FindShape(shape.Located(TopLoc_Location()), label, False):
        return PartNames(name=None, children=tuple(_tree(tool, c) for c in _shape_children(shape)))
    if XCAFDoc_ShapeTool.IsAssembly_s(label):
        kids = _children(shape)
        components = TDF_LabelSequence()
        XCAFDoc_ShapeTool.GetComponents_s(label, components, False)
        # the assembly's compound holds its components in their labels' order
        instances = [_name(components.Value(i)) for i in range(1, components.Length() + 1)]
        if len(instances) != len(kids):
            instances = [None] * len(kids)
        children = tuple(replace(_tree(tool, c), instance=n) for c, n in zip(kids, instances, strict=True))
        return PartNames(name=_name(label), assembly=True, children=children)
    return PartNames(name=_name(label))


def _shape_children(shape: TopoDS_Shape) -> list[TopoDS_Shape]:
    """The children of a compound that is no product (they may be)."""
    return _children(shape) if shape.ShapeType() == TopAbs_COMPOUND else []


def named_step_reader() -> STEPCAFControl_Reader:
    """A document reader that keeps the products' names."""
    reader = STEPCAFControl_Reader()
    reader.SetNameMode(True)
    return reader


def read_named_step(reader: STEPCAFControl_Reader, path: str | os.PathLike) -> tuple[TopoDS_Shape, PartNames, Colours]:
    """The shape, product names and colours (:mod:`.styles`) of a STEP file ``reader``
    has parsed (its unit set: ``xstep.cascade.unit``)."""
    doc = _document()
    if not reader.Transfer(doc):
        raise InputError(f"{path}: the STEP file holds no shape")
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    free = TDF_LabelSequence()
    tool.GetFreeShapes(free)
    found = [(free.Value(i), XCAFDoc_ShapeTool.GetShape_s(free.Value(i))) for i in range(1, free.Length() + 1)]
    labels = [label for label, shape in found if not shape.IsNull()]
    shapes = [shape for _, shape in found if not shape.IsNull()]
    if not shapes:
        raise InputError(f"{path}: the STEP file holds no shape")
    if len(shapes) == 1:
        return shapes[0], _tree(tool, shapes[0]), read_colours(labels, shapes[0])
    top = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(top)
    for s in shapes:
        builder.Add(top, s)
    names = PartNames(name=None, children=tuple(_tree(tool, s) for s in shapes))
    return top, names, read_colours(labels, top)


def named_document(
    shape: TopoDS_Shape, names: PartNames, top_name: str | None = None, colours: Colours | None = None
) -> TDocStd_Document:
    """A document of ``shape`` (rebuilt in the tree ``names`` describes) whose
    products carry the names and whose solids and faces the ``colours`` (in
    ``shape``'s numbering, :mod:`.styles`); ``top_name`` renames the top product."""
    doc = _document()
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    if top_name is not None and names.name is not None:
        names = PartNames(name=top_name, assembly=names.assembly, children=names.children)
    _add(tool, shape, names)
    tool.UpdateAssemblies()
    if colours:
        painted, given = paint(doc, shape, colours), len(colours.solids) + len(colours.faces)
        if painted != given:
            raise OccError(f"the document took {painted} of the part's {given} colours")
    return doc


def _paired(shape: TopoDS_Shape, names: PartNames):
    """``shape``'s children with their names; an :class:`OccError` where the deformed
    part's tree of compounds is not the input's."""
    children = _children(shape)
    if len(children) != len(names.children):
        raise OccError("the deformed part's tree of compounds is not the input's")
    return zip(children, names.children, strict=True)


def _add(tool: XCAFDoc_ShapeTool, shape: TopoDS_Shape, names: PartNames) -> None:
    """Add ``shape`` as a free shape or, for a node that is no product, its children."""
    if names.name is None and not names.children:  # no product of its own: a part without a name
        tool.AddShape(shape, False, False)
    elif names.name is None:
        for child, child_names in _paired(shape, names):
            _add(tool, child, child_names)
    else:
        _label(tool, shape, names)


def _label(tool: XCAFDoc_ShapeTool, shape: TopoDS_Shape, names: PartNames) -> TDF_Label:
    """The named label of a product node: a part, or an assembly of its children's
    labels (a child that is no product a part named "")."""
    if names.assembly:
        label = tool.NewShape()
        for child, child_names in _paired(shape, names):
            if child_names.name is None:
                child_names = PartNames(name="", instance=child_names.instance)
            component = tool.AddComponent(label, _label(tool, child, child_names), TopLoc_Location())
            if child_names.instance is not None:
                TDataStd_Name.Set_s(component, TCollection_ExtendedString(child_names.instance))
    else:
        label = tool.AddShape(shape, False, False)
    TDataStd_Name.Set_s(label, TCollection_ExtendedString(names.name))
    return label
