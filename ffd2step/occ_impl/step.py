"""STEP writing and reading (issue 3, item 3; DESIGN notes "Open CASCADE").

Every ``Interface_Static`` setting is asserted to have taken effect: they
silently return False before ``STEPControl_Controller.Init_s()`` and refuse bad
values. The product name is set on the model's ``StepBasic_Product`` entities
(``write.step.product.name`` would get a counter appended), and the header gets a
fixed timestamp so that the same input gives a byte-identical file.
"""

from __future__ import annotations

import os
from enum import StrEnum
from pathlib import Path

from OCP.APIHeaderSection import APIHeaderSection_MakeHeader
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.Message import Message, Message_Gravity
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Controller, STEPControl_Reader, STEPControl_Writer
from OCP.TCollection import TCollection_HAsciiString
from OCP.TopAbs import TopAbs_COMPOUND
from OCP.TopoDS import TopoDS_Iterator, TopoDS_Shape

from .. import __version__
from ..errors import InputError, OccError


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


#: The header timestamp of every file: fixed, so output is reproducible.
TIMESTAMP = "2000-01-01T00:00:00"

_initialised = False


def _init() -> None:
    global _initialised
    if not _initialised:
        STEPControl_Controller.Init_s()
        for printer in Message.DefaultMessenger_s().Printers():
            printer.SetTraceLevel(Message_Gravity.Message_Fail)
        _initialised = True


def set_static(name: str, value: str | int) -> None:
    """Set an OCCT static and check it took (build123d-style: no silent failure)."""
    _init()
    if isinstance(value, int):
        ok = Interface_Static.SetIVal_s(name, value) and Interface_Static.IVal_s(name) == value
    else:
        ok = Interface_Static.SetCVal_s(name, value) and Interface_Static.CVal_s(name) == value
    if not ok:
        raise OccError(f"Open CASCADE refused the STEP setting {name} = {value!r}")


def write_step(
    shape: TopoDS_Shape,
    path: str | os.PathLike,
    product_name: str,
    schema: Schema | str = Schema.AP214,
    unit: Unit | str = Unit.MM,
    file_name: str | None = None,
) -> None:
    """Write ``shape`` to ``path`` (the caller handles temporary names and renames);
    ``file_name`` is the name recorded in the header (default: ``path``'s)."""
    schema, unit = Schema(schema), Unit(unit)
    set_static("write.step.schema", schema.occ_name)
    set_static("write.step.unit", unit.occ_name)
    set_static("xstep.cascade.unit", unit.occ_name)  # the shape's numbers are in this unit: no scaling
    set_static("write.surfacecurve.mode", 1)  # keep pcurves (DESIGN: FreeCAD needs them)
    set_static("write.precision.mode", 0)
    writer = STEPControl_Writer()
    status = writer.Transfer(shape, STEPControl_AsIs)
    if status != IFSelect_RetDone:
        raise OccError(f"STEP transfer failed ({status.name})")
    model = writer.Model()
    name = TCollection_HAsciiString(product_name)
    # one product per part, and one for the assembly of a compound's parts; each comes
    # before its part's geometry, so the scan stops at the last one
    expected = 1 + _children(shape) if shape.ShapeType() == TopAbs_COMPOUND else 1
    named = 0
    for i in range(1, model.NbEntities() + 1):
        ent = model.Value(i)
        if type(ent).__name__ == "StepBasic_Product":
            ent.SetName(name)
            ent.SetId(name)
            named += 1
            if named == expected:
                break
    if named == 0:
        raise OccError("the STEP model has no product to name")
    header = APIHeaderSection_MakeHeader(model)
    if not header.IsDone():
        raise OccError("cannot edit the STEP header")
    header.SetName(TCollection_HAsciiString(file_name or Path(path).name))
    header.SetTimeStamp(TCollection_HAsciiString(TIMESTAMP))
    header.SetOriginatingSystem(TCollection_HAsciiString(f"ffd2step {__version__}"))
    header.SetAuthorValue(1, TCollection_HAsciiString(""))
    status = writer.Write(str(path))
    if status != IFSelect_RetDone:
        raise OccError(f"writing {path} failed ({status.name})")


def _children(shape: TopoDS_Shape) -> int:
    it, n = TopoDS_Iterator(shape), 0
    while it.More():
        n += 1
        it.Next()
    return n


def read_step(path: str | os.PathLike, unit: Unit | str = Unit.MM) -> TopoDS_Shape:
    """Read a STEP file; coordinates come back in ``unit``."""
    unit = Unit(unit)
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    set_static("xstep.cascade.unit", unit.occ_name)
    reader = STEPControl_Reader()
    status = reader.ReadFile(str(path))
    if status != IFSelect_RetDone:
        raise InputError(f"{path}: not a readable STEP file ({status.name})")
    if reader.TransferRoots() == 0:
        raise InputError(f"{path}: the STEP file holds no shape")
    return reader.OneShape()


def product_names(path: str | os.PathLike) -> list[str]:
    """The names of the products in a STEP file."""
    _init()
    reader = STEPControl_Reader()
    if reader.ReadFile(str(path)) != IFSelect_RetDone:
        raise InputError(f"{path}: not a readable STEP file")
    model = reader.StepModel()
    out = []
    for i in range(1, model.NbEntities() + 1):
        ent = model.Value(i)
        if type(ent).__name__ == "StepBasic_Product":
            out.append(ent.Name().ToCString())
    return out


def plain_round_trip(shape: TopoDS_Shape, path: str | os.PathLike, unit: Unit | str = Unit.MM) -> tuple[float, float]:
    """Open CASCADE alone: write ``shape`` with the same settings and read it back,
    no naming, header edits or checks. Returns (write seconds, read seconds); the
    benchmark's yardstick for the cost of a conversion. Each includes releasing the
    writer or reader (their STEP models), as a conversion's write and reload do."""
    import time

    unit = Unit(unit)
    set_static("write.step.schema", Schema.AP214.occ_name)
    set_static("write.step.unit", unit.occ_name)
    set_static("xstep.cascade.unit", unit.occ_name)
    set_static("write.surfacecurve.mode", 1)
    t0 = time.perf_counter()
    writer = STEPControl_Writer()
    if writer.Transfer(shape, STEPControl_AsIs) != IFSelect_RetDone or writer.Write(str(path)) != IFSelect_RetDone:
        raise OccError("plain STEP write failed")
    del writer
    t1 = time.perf_counter()
    reader = STEPControl_Reader()
    if reader.ReadFile(str(path)) != IFSelect_RetDone:
        raise OccError("plain STEP read failed")
    reader.TransferRoots()
    read = reader.OneShape()
    del reader, read
    return t1 - t0, time.perf_counter() - t1
