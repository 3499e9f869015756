"""STEP writing and reading (docs/design.md, Open CASCADE facts).

Every ``Interface_Static`` setting is asserted to have taken effect: they
silently return False before ``STEPControl_Controller.Init_s()`` and refuse bad
values. The product name is set on the model's ``StepBasic_Product`` entities
(``write.step.product.name`` would get a counter appended), and the header gets a
fixed timestamp so that the same input gives a byte-identical file. The header's
FILE_DESCRIPTION list carries what the file was made from (:mod:`ffd2step.io.provenance`),
each string asserted to have taken, like the settings.

Reals: Open CASCADE's STEP writer keeps 12 decimals (``%.12f``) from 0.1 to 1000
and 13 significant digits (``%.12E``) elsewhere, so a file moves every number by
up to 5e-12 of itself; a flat solid's volume or a part far from the origin then
fails a round-trip check of 1e-9. Its zero suppression looks for the exponent in
the first 16 characters only, so more digits cannot simply be asked of it. The
model is therefore sent through a ``StepData_StepWriter`` of its own with
:data:`~ffd2step.step.text.REAL_FORMAT` (the STEP text writer's too) and no zero
suppression: every double from 1e-99 to 1e100 in magnitude is read back bit for bit
(docs/design.md, Open CASCADE facts).

Open CASCADE's messages (its default printer writes them to stdout, in colour) are
captured while a file is read or written (:func:`occ_messages`) and summarized in
the error they explain; nothing reaches the terminal.

Progress: OCP binds ``Message_ProgressIndicator`` without a constructor (``TypeError:
No constructor defined`` on a Python subclass), so OCCT's own progress ranges cannot
reach Python. Writing and reading report instead after each of their Open CASCADE
steps (transfer, file; file, transfer) to an optional ``progress(fraction)`` callback.

Owns: STEP writing and reading, schema and unit settings. Layer ``occ_impl``: may import
base, ``geometry``, ``io``, ``mesh``, ``core``, ``cad``, ``step`` and OCP (the only layer that may).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from OCP.APIHeaderSection import APIHeaderSection_MakeHeader
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_CheckIterator, Interface_HArray1OfHAsciiString, Interface_Static
from OCP.Message import Message, Message_Gravity, Message_PrinterOStream
from OCP.Standard import Standard_Failure
from OCP.STEPCAFControl import STEPCAFControl_Writer
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Controller, STEPControl_Reader, STEPControl_Writer
from OCP.StepData import StepData_StepWriter
from OCP.TCollection import TCollection_HAsciiString
from OCP.TColStd import TColStd_SequenceOfAsciiString
from OCP.TopAbs import TopAbs_COMPOUND
from OCP.TopoDS import TopoDS_Iterator, TopoDS_Shape

from .. import __version__
from ..errors import InputError, OccError
from ..io.atomic import discard, new_temporary
from ..settings import Schema, Unit
from ..step.presentation import in_fixed_order
from ..step.text import REAL_FORMAT, REAL_FORMAT_OUTSIDE, REAL_FORMAT_RANGE, TIMESTAMP
from .names import PartNames, named_document
from .styles import Colours

#: The length unit names ``STEPControl_Reader.FileUnits`` gives (lower-cased): SI
#: units by prefix and "metre", conversion-based ones by the name in the file.
FILE_UNIT_NAMES = {
    "millimetre": Unit.MM,
    "millimeter": Unit.MM,
    "mm": Unit.MM,
    "metre": Unit.M,
    "meter": Unit.M,
    "m": Unit.M,
    "inch": Unit.IN,
    "in": Unit.IN,
}


#: progress(fraction): the share (0 to 1) of a write or read done so far.
StepProgress = Callable[[float], None]

#: The share of a write that its transfer to a STEP model is, and of a read that
#: parsing the file is (the rest: writing the file, transferring the shapes).
FIRST_STEP_SHARE = 0.5

#: How the STEP text reaches the file. OCP's ``Print`` collects all of it in one
#: string and hands Python a copy: three copies of the text at once beside Open
#: CASCADE's own lines, 1.4 times the writing's peak memory; taking the lines one by
#: one costs about 3 µs a line instead (``python scripts/step_text.py --meshes
#: fandisk rocker-arm``: rocker-arm's 3 million lines, 154 MB, 1,697 MB at the peak
#: printed whole, 1,232 MB line by line, in 15.9 s and 20.0 s). Up to this many
#: lines (some 200 MB) the text is printed whole, above it written
#: :data:`LINES_PER_WRITE` lines at a time.
LINES_PRINTED_WHOLE = 4_000_000
LINES_PER_WRITE = 4096

_initialised = False


def _init() -> None:
    global _initialised
    if not _initialised:
        STEPControl_Controller.Init_s()
        for printer in Message.DefaultMessenger_s().Printers():
            printer.SetTraceLevel(Message_Gravity.Message_Fail)
        _initialised = True


class MessageLog:
    """The Open CASCADE failure messages of one :func:`occ_messages` block, filled on exit."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def summary(self, fallback: str) -> str:
        """The first message, cleaned of OCCT's stars, with a count of the others."""
        if not self.lines:
            return fallback
        first = self.lines[0]
        more = len(self.lines) - 1
        return first + (f" (and {more} more message{'s' if more > 1 else ''})" if more else "")


@contextmanager
def occ_messages() -> Iterator[MessageLog]:
    """Send Open CASCADE's messages to a temporary file instead of its printers (the
    default one writes to stdout with colour codes) for the duration of the block;
    the yielded log holds the failure messages, one line each, after it."""
    _init()
    messenger = Message.DefaultMessenger_s()
    saved = list(messenger.Printers())
    name = str(new_temporary(tempfile.gettempdir(), "ffd2step-occ", ".log"))  # removed by the next run if killed
    log = MessageLog()
    printer = Message_PrinterOStream(name, False, Message_Gravity.Message_Fail)
    printer.SetToColorize(False)
    messenger.ChangePrinters().Clear()
    messenger.AddPrinter(printer)
    try:
        yield log
    finally:
        printer.Close()
        messenger.RemovePrinter(printer)
        for p in saved:
            messenger.AddPrinter(p)
        try:
            text = Path(name).read_text(errors="replace")
        finally:
            discard(name)
        for line in text.splitlines():
            line = " ".join(line.strip().strip("*").split())
            if line:
                log.lines.append(line)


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
    progress: StepProgress | None = None,
    descriptions: list[str] | None = None,
    names: PartNames | None = None,
    colours: Colours | None = None,
) -> None:
    """Write ``shape`` to ``path`` (the caller handles temporary names and renames);
    ``names``: a CAD part's product names and assemblies, ``shape`` rebuilt in their
    tree (``product_name`` then renames the top product only), and ``colours`` its
    solids' and faces' (:mod:`.styles`; only with ``names``);
    ``file_name`` is the name recorded in the header (default: ``path``'s);
    ``descriptions`` the header's FILE_DESCRIPTION strings (default: Open CASCADE's
    one, "Open CASCADE Model"); ``progress`` hears after the transfer and after the
    file is written."""
    schema, unit = Schema(schema), Unit(unit)
    set_static("write.step.schema", schema.occ_name)
    set_static("write.step.unit", unit.occ_name)
    set_static("xstep.cascade.unit", unit.occ_name)  # the shape's numbers are in this unit: no scaling
    set_static("write.surfacecurve.mode", 1)  # keep pcurves (FreeCAD needs them)
    set_static("write.precision.mode", 0)
    writer, _owner = _transferred(shape, product_name, names, colours)
    if progress is not None:
        progress(FIRST_STEP_SHARE)
    model = writer.Model()
    header = APIHeaderSection_MakeHeader(model)
    if not header.IsDone():
        raise OccError("cannot edit the STEP header")
    header.SetName(TCollection_HAsciiString(file_name or Path(path).name))
    header.SetTimeStamp(TCollection_HAsciiString(TIMESTAMP))
    header.SetOriginatingSystem(TCollection_HAsciiString(f"ffd2step {__version__}"))
    header.SetAuthorValue(1, TCollection_HAsciiString(""))
    if descriptions:
        set_descriptions(header, descriptions)
    with occ_messages():  # its messages go nowhere near the terminal
        _write_model(writer, path)
    if colours:  # the document writer numbers them in an order of its hash maps
        text = Path(path).read_bytes().decode("latin-1")
        Path(path).write_bytes(in_fixed_order(text).encode("latin-1"))
    if progress is not None:
        progress(1.0)


def _transferred(shape: TopoDS_Shape, product_name: str, names: PartNames | None, colours: Colours | None = None):
    """(the writer holding ``shape`` transferred, with its products named and
    coloured; what must live as long as the writer)."""
    if names is not None:
        caf = STEPCAFControl_Writer()
        caf.SetNameMode(True)
        doc = named_document(shape, names, product_name, colours)
        with occ_messages() as log:
            ok = caf.Transfer(doc, STEPControl_AsIs)
        if not ok:
            raise OccError(f"STEP transfer failed ({log.summary('the document writer refused the part')})")
        writer = caf.ChangeWriter()
        _number_usages(writer.Model())
        return writer, (caf, doc)
    writer = STEPControl_Writer()
    with occ_messages() as log:
        status = writer.Transfer(shape, STEPControl_AsIs)
    if status != IFSelect_RetDone:
        raise OccError(f"STEP transfer failed ({log.summary(status.name)})")
    _name_products(writer.Model(), shape, product_name)
    return writer, None


def _number_usages(model) -> None:
    """Number the assembly usages 1, 2, ... in file order: Open CASCADE numbers them
    by a counter of the process, so a second file written would differ."""
    count = 0
    for i in range(1, model.NbEntities() + 1):
        ent = model.Value(i)
        if type(ent).__name__ == "StepRepr_NextAssemblyUsageOccurrence":
            count += 1
            ent.SetId(TCollection_HAsciiString(str(count)))
            if ent.Id().ToCString() != str(count):
                raise OccError("cannot number the STEP file's assembly usages")


def _name_products(model, shape: TopoDS_Shape, product_name: str) -> None:
    """Give the model's products ``product_name``: one product per part, and one for
    the assembly of a compound's parts; each comes before its part's geometry, so the
    scan stops at the last one."""
    name = TCollection_HAsciiString(product_name)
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


def set_descriptions(header: APIHeaderSection_MakeHeader, strings: list[str]) -> None:
    """Make ``strings`` the header's FILE_DESCRIPTION list, and check that each took."""
    values = Interface_HArray1OfHAsciiString(1, len(strings))
    for i, s in enumerate(strings, 1):
        values.SetValue(i, TCollection_HAsciiString(s))
    header.SetDescription(values)
    got = [header.DescriptionValue(i).ToCString() for i in range(1, header.NbDescription() + 1)]
    if got != list(strings):
        raise OccError(f"Open CASCADE refused the STEP header's description {strings!r} (it holds {got!r})")


def _write_model(writer: STEPControl_Writer, path: str | os.PathLike) -> None:
    """Write the transferred model to ``path`` with its reals in :data:`REAL_FORMAT`
    (what ``STEPControl_Writer.Write`` does, with no file modifiers, but for the
    real format). Raises OccError where Open CASCADE fails, and the file's OSError
    (a full disk) as it is."""
    sw = StepData_StepWriter(writer.Model())
    sw.FloatWriter().SetFormat(REAL_FORMAT_OUTSIDE, True)  # True: no zero suppression
    sw.FloatWriter().SetFormatForRange(REAL_FORMAT, *REAL_FORMAT_RANGE)
    floats = sw.FloatWriter()
    if (floats.MainFormat(), floats.FormatForRange(), floats.Options()) != (
        REAL_FORMAT_OUTSIDE,
        REAL_FORMAT,
        (False, True, *REAL_FORMAT_RANGE),
    ):
        raise OccError(f"Open CASCADE refused the STEP real formats {REAL_FORMAT!r}, {REAL_FORMAT_OUTSIDE!r}")
    try:
        sw.SendModel(writer.WS().Protocol())
    except Standard_Failure as exc:
        raise OccError(f"the STEP writer failed: {exc}") from exc
    fails = _fail_messages(sw.CheckList())
    if fails:
        more = f" (and {len(fails) - 1} more)" if len(fails) > 1 else ""
        raise OccError(f"the STEP writer refused the model: {fails[0]}{more}")
    if sw.NbLines() <= LINES_PRINTED_WHOLE:
        _print_whole(sw, path)
    else:
        _print_by_lines(sw, path)


def _print_whole(sw: StepData_StepWriter, path: str | os.PathLike) -> None:
    """The writer's text through its ``Print`` (into a :class:`_Text`), then to ``path``."""
    text = _Text()
    try:
        done = sw.Print(text)
    except Standard_Failure as exc:
        raise OccError(f"writing the STEP text failed: {exc}") from exc
    if not done:
        raise OccError("the STEP text stream failed")
    with open(path, "wb") as out:
        out.writelines(text)


def _print_by_lines(sw: StepData_StepWriter, path: str | os.PathLike) -> None:
    """What ``Print`` writes, :data:`LINES_PER_WRITE` lines at a time: each line is a
    short call that runs no Python code, so errors and interrupts unwind as any other."""
    line, count = sw.Line, sw.NbLines()
    with open(path, "wb") as out:
        for start in range(1, count + 1, LINES_PER_WRITE):
            lines = range(start, min(start + LINES_PER_WRITE, count + 1))
            try:
                text = "\n".join([line(i).ToCString() for i in lines]).encode()
            except UnicodeDecodeError:  # a name's character split across two lines
                text = b"\n".join([_line_bytes(line(i)) for i in lines])
            out.write(text + b"\n")


class _Text(list):
    """The STEP text as ``StepData_StepWriter.Print`` hands it over (OCP: all of it
    in one ``write``). Open CASCADE's stream calls ``write`` and ``flush``: Python
    code there would run signal handlers, and an exception raised into the stream
    (the KeyboardInterrupt of a SIGTERM or Ctrl-C, the OSError of a full disk) ends
    the process (``std::terminate``), leaving temporary files behind. So both are C
    built-ins that raise nothing, and the file is written after ``Print`` returns,
    where such an exception unwinds as any other."""

    write = list.append
    flush = list.__len__


def _line_bytes(line: TCollection_HAsciiString) -> bytes:
    """One line of STEP text as bytes. Open CASCADE splits a long string's line at
    any byte, also inside a UTF-8 character of a name (kept as UTF-8, which Open
    CASCADE's and FreeCAD's readers take; its \\X2\\ directives they misread), and
    such a line is not UTF-8: its bytes are then taken one by one (OCP hands a
    ``char`` over as Latin-1)."""
    try:
        return line.ToCString().encode()
    except UnicodeDecodeError:
        return "".join([line.Value(j) for j in range(1, line.Length() + 1)]).encode("latin-1")


def _fail_messages(checks: Interface_CheckIterator) -> list[str]:
    """The failure messages of a writer's check list, one line each."""
    out = []
    checks.Start()
    while checks.More():
        check = checks.Value()
        out += [check.CFail(i, True) for i in range(1, check.NbFails() + 1)]
        checks.Next()
    return out


def _children(shape: TopoDS_Shape) -> int:
    it, n = TopoDS_Iterator(shape), 0
    while it.More():
        n += 1
        it.Next()
    return n


def _parsed(path: str | os.PathLike, reader=None):
    """A reader (by default a new ``STEPControl_Reader``; or a ``STEPCAFControl_Reader``)
    that has parsed the STEP file at ``path``, nothing transferred yet;
    :class:`InputError` where there is no such file or it does not parse."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if path.is_dir():
        raise InputError(f"{path}: is a directory, not a STEP file")
    _init()
    reader = STEPControl_Reader() if reader is None else reader
    with occ_messages() as log:
        status = reader.ReadFile(str(path))
    if status != IFSelect_RetDone:
        raise InputError(f"{path}: not a readable STEP file ({log.summary(status.name)})")
    return reader


def read_step(
    path: str | os.PathLike, unit: Unit | str = Unit.MM, progress: StepProgress | None = None
) -> TopoDS_Shape:
    """Read a STEP file; coordinates come back in ``unit``."""
    return read_step_as(path, unit, progress)[0]


def read_step_as(
    path: str | os.PathLike, unit: Unit | str | None = None, progress: StepProgress | None = None
) -> tuple[TopoDS_Shape, Unit]:
    """Read a STEP file -> (shape, the unit of its coordinates).

    ``unit`` None reads it in the unit the file declares; another unit scales the
    shape into that one on transfer (OCCT's ``xstep.cascade.unit``). ``progress``
    hears after the file is parsed and after its shapes are transferred.
    """
    path = Path(path)
    reader = _parsed(path)
    if progress is not None:
        progress(FIRST_STEP_SHARE)
    unit = set_read_unit(reader, path, unit)
    with occ_messages() as log:
        roots = reader.TransferRoots()
    if roots == 0:
        raise InputError(f"{path}: the STEP file holds no shape ({log.summary('nothing transferred')})")
    if progress is not None:
        progress(1.0)
    return reader.OneShape(), unit


def set_read_unit(reader: STEPControl_Reader, path: str | os.PathLike, unit: Unit | str | None) -> Unit:
    """Set the unit a parsed (not yet transferred) STEP file is transferred in:
    ``unit``, or where None the unit the file declares; returns it."""
    unit = file_unit(reader, path) if unit is None else Unit(unit)
    set_static("xstep.cascade.unit", unit.occ_name)
    return unit


def file_unit(reader: STEPControl_Reader, path: str | os.PathLike) -> Unit:
    """The length unit a read (not yet transferred) STEP file declares; mm if none."""
    lengths, angles, solid_angles = (TColStd_SequenceOfAsciiString() for _ in range(3))
    reader.FileUnits(lengths, angles, solid_angles)
    names = list(dict.fromkeys(lengths.Value(i).ToCString() for i in range(1, lengths.Length() + 1)))
    if not names:
        return Unit.MM
    known = [FILE_UNIT_NAMES.get(n.strip().lower()) for n in names]
    if None in known:
        bad = names[known.index(None)]
        raise InputError(f"{path}: the file's length unit '{bad}' is none of mm, m, in: name one to read it in")
    if len(set(known)) > 1:
        raise InputError(f"{path}: the file declares several length units ({', '.join(names)}): name one to read it in")
    return known[0]  # type: ignore[return-value]


def product_names(path: str | os.PathLike) -> list[str]:
    """The names of the products in a STEP file."""
    reader = _parsed(path)  # the model's entities live as long as their reader
    model = reader.StepModel()
    out = []
    for i in range(1, model.NbEntities() + 1):
        ent = model.Value(i)
        if type(ent).__name__ == "StepBasic_Product":
            out.append(ent.Name().ToCString())
    return out
