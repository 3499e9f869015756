"""The ``ffd2step`` command line: a thin layer over :mod:`ffd2step.app.api`.

Exit codes (the one map from an exception to a code and a line: :mod:`.output`):
0 success; 1 a verification failed; 2 bad input or usage; 3 an internal error; 130
interrupted (SIGINT), 143 terminated (SIGTERM). Errors are one line on stderr
(``--debug``, before or after the command, adds a traceback and changes nothing
else); no command leaves a partial file behind. The console script
runs :func:`main` under :mod:`.supervisor`, which makes signals take effect at once
also inside Open CASCADE's long calls. Every output path is checked before any
work: it must not be a file the same command reads or another of its outputs, its
name must end as what is written there, and its directory must take it. A closed
stdout (``ffd2step info x.step | head -1``) ends the command quietly.

Open CASCADE is imported only by the commands that need it (``convert``,
``verify``, ``info``): ``--help`` and ``lattice`` run without it.

Owns: :func:`main` and one function a command (``cmd_convert``, ``cmd_lattice``,
``cmd_verify``, ``cmd_info``); their syntax is :mod:`.parser`'s, what they say on
failure :mod:`.output`'s. Layer ``cli``: may import every layer.
"""

from __future__ import annotations

import os
import signal
import sys
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import InputError, Interrupted, LatticeError, VerificationError
from ..settings import SHAPE_OPTIONS, Settings
from .output import EXIT_PIPE, Progress, failure, said, spoken
from .parser import build_parser

if TYPE_CHECKING:
    import numpy as np


def _say(args, text: str) -> None:
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr)


def _make_lattice(args, mesh):
    """The lattice a command's options describe: a lattice file's (``--lattice`` as
    it is, ``--from`` then DEFORMATIONS) or a new one over ``mesh``'s box."""
    from ..app.lattice_setup import make_lattice

    return make_lattice(mesh, _settings(args))


def _settings(args) -> Settings:
    """The options of ``convert`` (or ``lattice``: those of the lattice) as
    :class:`.Settings`: what the user gave, the defaults for the rest."""
    rotate, box = getattr(args, "rotate", None), getattr(args, "box", None)
    given = {
        "lattice": getattr(args, "lattice", None),
        "source": getattr(args, "source", None),
        "degree": args.degree,
        "points": args.points,
        "margin": args.margin,
        "rotate": None if rotate is None else parse_triple("--rotate", rotate, what="X,Y,Z (degrees)"),
        "box": None if box is None else parse_box(box),
        "deformations": tuple(getattr(args, "deformations", None) or ()),
        "shaped": tuple(name for name in SHAPE_OPTIONS if getattr(args, name, None) is not None),
        **{name: getattr(args, name, None) for name in ("frames", "patches", "method", "levels", "schema", "unit")},
        "name": getattr(args, "name", None),
        "verify": not args.no_verify if hasattr(args, "no_verify") else None,
        **{name: getattr(args, name, None) for name in ("allow_folded", "require_solid", "samples", "approximate")},
    }
    return Settings(**{name: value for name, value in given.items() if value is not None})


def parse_triple(option: str, text: str, part: str | None = None, what: str = "X,Y,Z") -> np.ndarray:
    """(3,) float from ``"X,Y,Z"``, the command-line value ``text`` of ``option`` (or
    ``part`` of it), or a one-line :class:`LatticeError`."""
    import numpy as np  # here: the help imports this module

    part = text if part is None else part
    try:
        values = np.array([float(p) for p in part.split(",")])
    except ValueError:
        values = np.zeros(0)
    if len(values) != 3:
        raise LatticeError(f"{option} {text}: expected {what}, three numbers separated by commas")
    if not np.all(np.isfinite(values)):
        raise LatticeError(f"{option} {text}: the values must be finite")
    return values


def parse_box(text: str) -> tuple[np.ndarray, np.ndarray]:
    """``--box X,Y,Z:LX,LY,LZ`` -> (origin (3,), lengths (3,)), the lengths positive."""
    import numpy as np

    parts = text.split(":")
    if len(parts) != 2:
        raise LatticeError(f"--box {text}: expected X,Y,Z:LX,LY,LZ (the origin corner, then the lengths)")
    origin = parse_triple("--box", text, parts[0], "the origin X,Y,Z before ':'")
    lengths = parse_triple("--box", text, parts[1], "the lengths LX,LY,LZ after ':'")
    if not np.all(lengths > 0):
        raise LatticeError(f"--box {text}: the lengths must be positive")
    return origin, lengths


STEP_SUFFIXES = (".step", ".stp")
LATTICE_SUFFIXES = (".json", ".prm")


def _check_paths(
    inputs: list[tuple[str, str | None]],
    outputs: list[tuple[str, str | None]],
    suffixes: dict[str, tuple[tuple[str, ...], str]] | None = None,
) -> None:
    """Before any work: no output is a file the command reads or another output, its
    name ends as what is written there does (``suffixes``: {what: (endings, the
    content)}), and each can be written (:func:`.atomic.check_writable`). Items are
    (what, path)."""
    from ..io.atomic import check_suffix, check_writable, same_file

    given_in = [(what, path) for what, path in inputs if path]
    given_out = [(what, path) for what, path in outputs if path]
    for n, (what, path) in enumerate(given_out):
        for source, src in given_in:
            if same_file(path, src):
                raise InputError(f"{path}: {what} names the {source} this command reads; choose another output")
        for other, second in given_out[n + 1 :]:
            if same_file(path, second):
                raise InputError(f"{path}: {what} and {other} name the same file")
    for what, path in given_out:
        if suffixes and what in suffixes:
            endings, content = suffixes[what]
            check_suffix(path, endings, f"{what} names {content} to write")
    for _, path in given_out:
        check_writable(path)


def _input_kind(path: str | os.PathLike) -> str:
    """What ``convert`` reads from ``path``: a CAD part or a mesh (by its ending)."""
    from ..app.cad_conversion import is_part

    return "CAD part" if is_part(path) else "mesh"


def _check_samples(args) -> None:
    if args.samples < 1:
        raise InputError(f"--samples must be at least 1, not {args.samples}")


def _is_batch(args) -> bool:
    """Several meshes, a directory of them, or an output directory written as one
    (``-o OUTDIR/``; one mesh with ``-o`` an existing directory is refused, as before)."""
    return len(args.mesh) > 1 or Path(args.mesh[0]).is_dir() or args.output.endswith(("/", os.sep))


def cmd_convert(args) -> int:
    _check_samples(args)
    if args.levels is not None and args.method != "uniform":
        raise InputError(f"--levels only applies to --method uniform (the method is {args.method})")
    if args.levels is not None and args.levels < 0:
        raise InputError(f"--levels must be 0 or more, not {args.levels}")
    if args.preview and _is_batch(args):
        raise InputError(
            "--preview draws one mesh: give one MESH and -o OUT.step (or run ffd2step lattice MESH -o L.json "
            "--preview P.png for each mesh)"
        )
    if _is_batch(args):
        return _convert_batch(args)
    if args.jobs is not None:
        raise InputError(f"-j {args.jobs} applies to several meshes, converted into a directory (-o OUTDIR/)")
    from ..app.cad_conversion import is_part
    from ..app.conversion import convert_file

    mesh = args.mesh[0]
    _check_paths(
        [(_input_kind(mesh), mesh), ("--lattice file", args.lattice)],
        [("-o", args.output), ("--report", args.report), ("--preview", args.preview)],
        {"-o": (STEP_SUFFIXES, "the STEP file")},
    )
    if is_part(mesh):
        _check_part_options(args)
    elif args.approximate is not None:
        raise InputError("--approximate applies to CAD parts only (STEP, IGES, BREP): a mesh's faces are exact")
    if args.json:
        return _convert_one_json(args, mesh)
    if args.preview and not is_part(mesh):  # before the long conversion, so that the user sees it early
        from ..app.preview import check_available
        from ..mesh.clean import load

        check_available()
        polygons = load(mesh, unit=args.unit)
        _write_preview(args, polygons, _make_lattice(args, polygons))
    progress = Progress(not args.quiet)

    def notify(kind: str, text: str) -> None:
        progress.done()
        _say(args, f"ffd2step: {kind}: {spoken(text)}")

    try:
        outcome = convert_file(
            mesh, args.output, _settings(args), report_path=args.report, progress=progress, notify=notify
        )
    finally:
        progress.done()
    if outcome.code:
        print(f"ffd2step: {spoken(outcome.error)}", file=sys.stderr)
        return outcome.code
    if not args.quiet and is_part(mesh):
        print(_part_line(args.output, outcome), file=sys.stderr)
    elif not args.quiet:
        report = outcome.report or {}
        checks = report.get("checks")
        dev = "not checked" if checks is None else f"max deviation {_deviation_of(checks)}"
        valid = "unchecked" if checks is None else ("valid" if report["valid"] else "INVALID")
        print(
            f"wrote {args.output}: {report['faces']} faces on {report['patches']} patches, "
            f"{report['solids']} solid(s), {report['shells']} shell(s), {valid}, {dev}, "
            f"{(report['step_bytes'] or 0) / 1e3:.1f} kB in {outcome.seconds:.1f} s",
            file=sys.stderr,
        )
    return 0


def _check_part_options(args) -> None:
    """The options that apply to meshes only, refused for a CAD part."""
    given = [
        flag
        for flag, used in (
            ("--preview", args.preview),
            ("--method", args.method != "exact"),
            ("--levels", args.levels is not None),
            ("--require-solid", getattr(args, "require_solid", False)),
        )
        if used
    ]
    if given:
        verb = "apply" if len(given) > 1 else "applies"
        raise InputError(f"{', '.join(given)} {verb} to meshes only, not to a CAD part (STEP, IGES, BREP)")


def _part_line(output: str, outcome) -> str:
    """A CAD part's line once written: faces per surface type, degree, check."""
    report = outcome.report or {}
    kinds = ", ".join(
        f"{k} {row['exact']}"
        + (f" ({row['split']} split into {row['pieces']})" if row.get("split") else "")
        + (f" +{row['fitted']} fitted" if row.get("fitted") else "")
        for k, row in report["faces_by_type"].items()
    )
    checks = report.get("checks")
    if checks is None:
        state = "not checked"
    else:
        state = "valid" if report["valid"] else "INVALID"
        state += f", max deviation {report['max_deviation'] / report['bbox_diagonal']:.1e} of the diagonal"
        state += _on_edges(checks["edge_points"], checks["edge_deviation"], report["bbox_diagonal"])
    du, dv = report["max_degree"]
    fitted = sum(row["fitted"] for row in report["faces_by_type"].values())
    exact = report["faces"] - fitted
    if report.get("fitted"):
        edges = sum(item.startswith("edge") for item in report["fitted"])
        state += (
            f"; {len(report['fitted']) - edges} faces and {edges} edges fitted to {report['approximate']:g} (largest"
            " fit error "
            f"{report['approximation_error']:.2g}"
            + ("" if report.get("fitted_deviation") is None else f", read back {report['fitted_deviation']:.2g}")
            + ")"
        )
    counted = f"{exact} faces exact" if not fitted else f"{report['faces']} faces, {exact} exact and {fitted} fitted"
    return (
        f"wrote {output}: {counted} ({kinds}), max degree {du} x {dv}, "
        f"{report['solids']} solid(s), {state}, {(report['step_bytes'] or 0) / 1e3:.1f} kB in {outcome.seconds:.1f} s"
    )


def _convert_one_json(args, mesh: str) -> int:
    """``convert MESH -o OUT.step --json``: one JSON line on stdout, as a batch's; an
    error is also said on stderr, as without --json."""
    from ..app.conversion import MeshOutcome, convert_file, strict_json

    t0 = time.perf_counter()
    progress = Progress(not args.quiet)
    try:
        outcome = convert_file(mesh, args.output, _settings(args), report_path=args.report, progress=progress)
    except Exception as exc:  # the JSON line says it too
        progress.done()
        if getattr(args, "debug", False):
            traceback.print_exc()
        code, line = failure(exc)
        outcome = MeshOutcome(mesh=mesh, output=None, code=code, seconds=time.perf_counter() - t0, error=line)
    finally:
        progress.done()
    print(strict_json(outcome.as_dict()), flush=True)
    if outcome.code:
        print(f"ffd2step: {said(outcome.code, outcome.error)}", file=sys.stderr)
    return outcome.code


def _outcome_line(outcome) -> str:
    """One mesh's line as it finishes: ``ok NAME.step: ...`` or ``FAILED MESH: why``."""
    if outcome.code:
        return f"FAILED {Path(outcome.mesh).name}: {spoken(outcome.error)}"
    report = outcome.report or {}
    valid = "unchecked" if report.get("checks") is None else ("valid" if report.get("valid") else "INVALID")
    solids = f"{outcome.solids} solid{'' if outcome.solids == 1 else 's'}"
    return f"ok {Path(outcome.output or '').name}: {outcome.faces} faces, {solids}, {valid}, {outcome.seconds:.1f} s"


def _outcome_table(outcomes, seconds: float) -> list[str]:
    """The final table, one row per mesh or part, and a line with the totals (a
    batch of CAD parts says parts, a mixed one files)."""
    from ..app.cad_conversion import is_part

    parts = sum(1 for o in outcomes if is_part(o.mesh))
    kind = "meshes" if parts == 0 else "parts" if parts == len(outcomes) else "files"
    rows = [({"meshes": "mesh", "parts": "part", "files": "file"}[kind], "faces", "solids", "seconds", "status")]
    for o in outcomes:
        rows.append(
            (
                Path(o.mesh).name,
                "-" if o.faces is None else str(o.faces),
                "-" if o.solids is None else str(o.solids),
                f"{o.seconds:.1f}",
                o.status,
            )
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = [
        "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))) for row in rows
    ]
    ok = sum(1 for o in outcomes if o.code == 0)
    rate = f", {60 * len(outcomes) / seconds:.2f} {kind} per minute" if seconds > 0 else ""
    lines.append(f"{ok} of {len(outcomes)} {kind} converted in {seconds:.1f} s{rate}")
    return lines


def _convert_batch(args) -> int:
    from ..app.batch import BatchInterrupted, convert_many, left_out, mesh_files, plan
    from ..app.conversion import strict_json

    if args.name:
        raise InputError("--name names one mesh's product: it cannot be given with several meshes")
    meshes = mesh_files(args.mesh)
    skipped = left_out(args.mesh)
    if skipped:
        _say(
            args,
            f"ffd2step: note: {len(skipped)} CAD file(s) left out ({', '.join(p.name for p in skipped[:3])}"
            f"{', ...' if len(skipped) > 3 else ''}): a directory holding meshes converts its meshes; name the"
            " parts to convert them",
        )
    jobs = plan(meshes, args.output, reports=bool(args.report))
    _check_paths(
        [(_input_kind(m), str(m)) for m in meshes] + [("--lattice file", args.lattice)],
        [("-o", str(out)) for _, out, _ in jobs] + [("--report", str(rep)) for _, _, rep in jobs if rep],
    )
    progress = Progress(not args.quiet and not args.json)
    done: list = []
    t0 = time.perf_counter()
    progress(f"0/{len(jobs)} meshes", 0.0)

    def finished(outcome) -> None:
        done.append(outcome)
        progress.done()
        if args.json:
            print(strict_json(outcome.as_dict()), flush=True)
        elif outcome.code or not args.quiet:
            print(_outcome_line(outcome), file=sys.stderr, flush=True)
            if not args.quiet:
                said = [("note", n) for n in outcome.notes] + [("warning", w) for w in outcome.warnings]
                for kind, text in said:
                    print(f"  {kind}: {spoken(text)}", file=sys.stderr, flush=True)
        progress(f"{len(done)}/{len(jobs)} meshes", len(done) / len(jobs))

    if args.jobs is not None and args.jobs < 1:
        raise InputError(f"-j must be at least 1, not {args.jobs}")
    try:
        outcomes = convert_many(jobs, _settings(args), workers=args.jobs, on_done=finished, failure=failure)
    except BatchInterrupted as exc:
        progress.done()
        print(f"ffd2step: {_stopped(exc.signum)}; {len(exc.written)} of {len(jobs)} meshes written", file=sys.stderr)
        return 128 + exc.signum
    progress.done()
    if not args.json and not args.quiet:
        for line in _outcome_table(outcomes, time.perf_counter() - t0):
            print(line, file=sys.stderr)
    return max((o.code for o in outcomes), default=0)


def _deviation(check, unit: str = "") -> str:
    unit = f" {unit}" if unit else ""
    return f"{check.max_deviation:.2g}{unit} ({check.max_deviation / check.bbox_diagonal:.1e} of diagonal)"


def _deviation_of(checks: dict) -> str:
    """:func:`_deviation` of a check report's dictionary (a report's ``checks``)."""
    return f"{checks['max_deviation']:.2g} ({checks['max_deviation'] / checks['bbox_diagonal']:.1e} of diagonal)"


def cmd_lattice(args) -> int:
    from ..io.lattice_json import write_lattice
    from ..mesh.clean import load

    if args.mesh and args.source:
        raise InputError("give a MESH (for a new lattice) or --from LATTICE.json (to deform), not both")
    if not args.mesh and not args.source and not args.box:
        raise InputError(
            "give a MESH to make a lattice for, --box for a lattice over a given box, or --from LATTICE.json "
            "to deform a lattice file"
        )
    _check_paths(
        [("mesh", args.mesh), ("--from file", args.source)],
        [("-o", args.output), ("--control-net", args.control_net), ("--preview", args.preview)],
        {
            "-o": (LATTICE_SUFFIXES, "the lattice file (JSON, or PyGeM's .prm)"),
            "--control-net": (STEP_SUFFIXES, "a STEP file"),
        },
    )
    if args.preview:
        from ..app.preview import check_available

        check_available()  # before anything is written
    from ..app.cad_conversion import is_part, part_file_lattice

    if args.mesh and is_part(args.mesh):  # a CAD part: the lattice convert makes over it
        mesh, lattice = None, part_file_lattice(args.mesh, _settings(args))
    else:
        mesh = load(args.mesh, unit=args.unit) if args.mesh else None
        lattice = _make_lattice(args, mesh)
    write_lattice(lattice, args.output)
    _say(
        args,
        f"wrote {args.output}: degree {' '.join(map(str, lattice.degree))}, "
        f"{'x'.join(map(str, lattice.counts))} control points",
    )
    if args.control_net:
        from ..app.api import write_control_net

        edges = write_control_net(lattice, args.control_net)
        _say(args, f"wrote {args.control_net}: the control net, {edges} edges")
    if args.preview:
        _write_preview(args, mesh, lattice)
    return 0


def _write_preview(args, mesh, lattice) -> None:
    """``--preview``: the mesh (or None) and the lattice's control net, before and after."""
    from ..app.preview import write_preview

    write_preview(mesh, lattice, args.preview)
    _say(args, f"wrote {args.preview}: the preview, before and after")


def cmd_verify(args) -> int:
    from ..app.api import verify_file
    from ..app.conversion import strict_json
    from ..io.atomic import atomic_write_text
    from ..io.lattice_json import read_lattice

    _check_samples(args)
    if not args.tolerance > 0:
        raise InputError(f"--tolerance must be positive, not {args.tolerance}")
    _check_paths(
        [("STEP file", args.step), ("mesh", args.mesh), ("lattice file", args.lattice)],
        [("--report", args.report)],
    )
    for option in ("frames", "patches"):
        if getattr(args, option) is not None:
            _say(
                args,
                f"ffd2step: note: --{option} is no longer used (verify reads the file's header and checks "
                "the file by its geometry)",
            )
    from ..app.cad_conversion import is_part

    if is_part(args.mesh):
        return _verify_part(args, read_lattice(args.lattice))
    progress = Progress(not args.quiet)
    mismatch = None
    try:
        lattice = read_lattice(args.lattice)
        rep, unit = verify_file(  # reads the mesh in the unit the file was written in
            args.step,
            args.mesh,
            lattice,
            unit=args.unit,
            samples=args.samples,
            tolerance=args.tolerance,
            allow_folded=args.allow_folded,
            progress=progress,
        )
    except VerificationError as exc:  # the file was made from another mesh or lattice, or from a part
        mismatch = exc
    finally:
        progress.done()
    if mismatch is not None:
        return _mismatch(args, mismatch)
    if args.report:
        data = {**rep.as_dict(), "unit": unit.value}
        atomic_write_text(args.report, strict_json(data, indent=1) + "\n")
    for note in rep.notes:
        _say(args, f"{args.step}: note: {spoken(note)}")
    if rep.passed:
        _say(
            args,
            f"{args.step}: OK ({rep.faces} faces, {rep.solids} solid(s), valid, "
            f"max deviation {_deviation(rep, unit.value)})",
        )
        return 0
    for f in rep.failures:
        print(f"{args.step}: {spoken(f)}", file=sys.stderr)
    return 1


def _mismatch(args, mismatch: VerificationError) -> int:
    """A file not made from the inputs given (another mesh, part or lattice, or the
    other kind of input): its lines on stderr, the report saying so, exit 1."""
    from ..app.conversion import strict_json
    from ..io.atomic import atomic_write_text

    if args.report:
        text = strict_json({"passed": False, "failures": mismatch.failures}, indent=1)
        atomic_write_text(args.report, text + "\n")
    for line in mismatch.failures:
        print(line, file=sys.stderr)
    return 1


def _verify_part(args, lattice) -> int:
    """``verify OUT.step --mesh PART.step --lattice L.json`` for a CAD part."""
    from ..app.cad_conversion import verify_part_file
    from ..app.conversion import strict_json
    from ..io.atomic import atomic_write_text

    tolerance = None if args.tolerance == _default_tolerance() else args.tolerance
    try:
        verified = verify_part_file(
            args.step, args.mesh, lattice, unit=args.unit, tolerance=tolerance, allow_folded=args.allow_folded
        )
    except VerificationError as exc:  # the file was made from another part or lattice, or from a mesh
        return _mismatch(args, exc)
    check = verified.check
    if args.report:
        atomic_write_text(args.report, strict_json(verified.as_dict(), indent=1) + "\n")
    for note in verified.notes:
        _say(args, f"{args.step}: note: {spoken(note)}")
    if verified.failures:
        for f in verified.failures:
            print(f"{args.step}: {spoken(f)}", file=sys.stderr)
        return 1
    fitted = ""
    if check.fitted_points:  # faces the file records as fitted, held to their tolerance
        recorded = verified.provenance
        fitted = (
            f"; {len(recorded.fitted)} fitted face(s) {check.fitted_deviation:.1e} off, within their tolerance "
            f"{recorded.approximate:g}"
        )
    edges = _on_edges(check.edge_points, check.edge_deviation, check.diagonal)
    _say(
        args,
        f"{args.step}: OK ({check.file.faces} faces, {check.file.solids} solid(s), valid, "
        f"max deviation {check.max_deviation / check.diagonal:.1e} of the diagonal{edges}{fitted})",
    )
    return 0


def _on_edges(points: int, deviation: float, diagonal: float) -> str:
    """`` (E on edges)``: the deviation of the ``points`` sampled on a part's edges,
    over the diagonal (nothing where none were)."""
    return f" ({deviation / diagonal:.1e} on edges)" if points else ""


def _default_tolerance() -> float:
    """The point check's bound for a mesh, the parser's default of ``--tolerance``."""
    from ..tolerances import CHECK_POINT_REL

    return CHECK_POINT_REL


#: How ``info`` says where a file's unit came from (:class:`.cad_conversion.FileFacts`).
UNIT_SOURCES = {
    "declared": " (as the file declares)",
    "asked": "",
    "IGES default": " (an IGES file is read in mm)",
    "none": " (a BREP file has no unit: its numbers as they are)",
}


def cmd_info(args) -> int:
    from ..app.cad_conversion import file_facts

    progress = Progress(True)
    try:
        got = file_facts(args.step, args.unit, progress)
    finally:
        progress.done()
    f, u = got.facts, got.unit
    if args.json:
        from ..app.conversion import strict_json

        print(strict_json(got.as_dict(), indent=1))
    else:
        (x0, y0, z0), (x1, y1, z1) = f.bbox
        print(f"{args.step}")
        print(f"  faces {f.faces}, shells {f.shells}, solids {f.solids}, free edges {f.free_edges}")
        print(f"  valid {'yes' if f.valid else 'NO'}")
        print(f"  unit {u}{UNIT_SOURCES[got.unit_source]}")
        print(f"  area {f.area:.10g} {u}^2, volume {f.volume:.10g} {u}^3")
        print(
            f"  bounding box ({x0:.6g}, {y0:.6g}, {z0:.6g}) - ({x1:.6g}, {y1:.6g}, {z1:.6g}) {u}"
            " (B-spline curves and surfaces boxed by their control points: it can be larger than the shape)"
        )
        print(f"  surface degrees {', '.join(f'{k}: {v}' for k, v in f.degrees.items())}")
        if got.products is not None:  # read as STEP
            print(f"  products {_listed(got.products)}")
            print(f"  colours {got.coloured[0]} solid(s), {got.coloured[1]} face(s)")
            print(f"  made from {_made_from(got.made_from)}")
    return 0


#: The product names ``info`` lists, at most.
LISTED_NAMES = 8


def _listed(names: tuple[str, ...]) -> str:
    """Product names as ``info`` lists them: quoted, the first :data:`LISTED_NAMES`."""
    if not names:
        return "none"
    shown = ", ".join(f'"{n}"' for n in names[:LISTED_NAMES])
    return shown + (f", ... ({len(names)} in all)" if len(names) > LISTED_NAMES else "")


def _made_from(record) -> str:
    """What a file's header records it was made from, in a line (:mod:`.io.provenance`)."""
    if record is None:
        return "not recorded (not written by ffd2step, or by a version before the record)"

    def short(digest: str) -> str:  # a sha256 digest's first 12 digits; another scheme's as it is
        return digest[: len("sha256:") + 12] + "..." if digest.startswith("sha256:") else digest

    if record.INPUT == "part":
        if record.approximate is None:
            fitted = ", every face and edge exact"
        else:
            edges = "" if record.fitted_edges is None else f" and {record.fitted_edges} edge(s)"
            fitted = f", {len(record.fitted)} face(s){edges} fitted to {record.approximate:g}"
        what = f"a part {short(record.part)} (method {record.method}{fitted})"
    else:
        what = f"a mesh {short(record.mesh)} (method {record.method}, patches {record.patches}, frames {record.frames})"
    unit = f", unit {record.unit}" if record.unit else ""
    return f"{what}, lattice {short(record.lattice)}{unit}, by ffd2step {record.version}"


COMMANDS = {"convert": cmd_convert, "lattice": cmd_lattice, "verify": cmd_verify, "info": cmd_info}


#: The signals a command stops on: removing its temporaries, saying so, exiting 128 + the signal.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _interrupted(signum, frame):
    """SIGINT, SIGTERM or SIGHUP: stop. They are ignored from here on, so that a second
    one (Ctrl-C goes to the supervisor and to this process) does not cut the clean-up
    short."""
    from ..io.atomic import stopping

    for s in STOP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    stopping()  # to the supervisor: cleaning up, in Python code
    raise Interrupted(signum)


def _catch_signals() -> dict:
    """Install :func:`_interrupted` (in the main thread; a signal the process was
    started with ignored stays ignored, as ``nohup`` and ``&`` ask); the handlers it
    replaced."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return {}
    previous = {}
    for s in STOP_SIGNALS:
        if signal.getsignal(s) != signal.SIG_IGN:
            previous[s] = signal.signal(s, _interrupted)
    return previous


def _stopped(signum: int) -> str:
    """How a stop by ``signum`` is said: "interrupted", or "interrupted by SIGTERM"."""
    return "interrupted" if signum == signal.SIGINT else f"interrupted by {signal.Signals(signum).name}"


def _closed_pipe() -> int:
    """The reader of our output went away (``| head``): say nothing more, anywhere."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    for fd in (1, 2):
        try:
            os.dup2(devnull, fd)
        except OSError:
            pass
    os.close(devnull)
    return EXIT_PIPE


def main(argv: list[str] | None = None) -> int:
    """Run ``ffd2step ARGV`` in this process: the exit code (SIGINT and SIGTERM stop it
    between Python bytecodes; the console script's :mod:`.supervisor` also inside
    Open CASCADE's calls)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = bool(getattr(args, "debug", False))
    previous = _catch_signals()
    try:
        return _run(args, debug)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _run(args, debug: bool) -> int:
    try:
        code = COMMANDS[args.command](args)
        sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
        return code
    except BrokenPipeError:
        return _closed_pipe()
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        try:
            print(f"ffd2step: {_stopped(signum)}; no output written", file=sys.stderr)
        except (OSError, ValueError):  # SIGHUP: the terminal may be gone
            pass
        return 128 + signum
    except Exception as exc:
        code, line = failure(exc, traceback_hint=True)
        try:
            if debug:
                traceback.print_exc()
            print(f"ffd2step: {said(code, line)}", file=sys.stderr)
        except BrokenPipeError:
            return _closed_pipe()
        return code


if __name__ == "__main__":
    from .supervisor import main as supervised

    sys.exit(supervised())
