"""The ``ffd2step`` command line: a thin layer over :mod:`ffd2step.api`.

Exit codes: 0 success; 1 a verification failed; 2 bad input or usage;
130 interrupted. Errors are one line on stderr (``--debug``, before or after the
command, adds a traceback and changes nothing else); no command leaves a partial
file behind. Every output path is checked before any work: it must not be a file
the same command reads or another of its outputs, and its directory must take it.
A closed stdout (``ffd2step info x.step | head -1``) ends the command quietly.

Open CASCADE is imported only by the commands that need it (``convert``,
``verify``, ``info``): ``--help`` and ``lattice`` run without it.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
import traceback
from pathlib import Path

from . import __version__
from .errors import Ffd2stepError, InputError, InternalError, VerificationError

EXAMPLES = """\
examples:
  ffd2step convert part.stl -o part.step --twist z:30
  ffd2step convert part.obj -o part.step --degree 2 2 2 --points 6 6 6 --noise 0.02:7 --report part.json
  ffd2step lattice part.stl -o lattice.json --points 5 5 5 --bend x:45 --move 2,2,4:0,0,3
  ffd2step lattice --from lattice.json -o twisted.json --twist z:30
  ffd2step convert part.stl -o part.step --lattice lattice.json --schema AP242 --unit m
  ffd2step convert part.stl -o part.step --twist z:30 --patches box      # the paper's patch per knot box
  ffd2step convert part.stl -o vertex.step --twist z:30 --method vertex  # baseline: vertices moved only
  ffd2step verify part.step --mesh part.stl --lattice lattice.json
  ffd2step info part.step --json

each command's --help has its own examples
"""

CONVERT_EXAMPLES = """\
examples:
  ffd2step convert part.stl -o part.step --twist z:30
  ffd2step convert part.obj -o part.step --points 6 6 6 --noise 0.02:7 --report part.json
  ffd2step convert part.stl -o part.step --lattice lattice.json --schema AP242 --unit m
  ffd2step convert part.stl -o part.step --twist z:30 --patches box         # the paper's patch per knot box
  ffd2step convert part.stl -o vertex.step --twist z:30 --method vertex     # baseline: vertices moved only
  ffd2step convert part.stl -o fine.step --method uniform --levels 3        # baseline: 3 subdivisions first
  ffd2step convert part.obj -o part.step --bend x:30 --require-solid        # exit 1 unless all closed solids
"""

LATTICE_EXAMPLES = """\
examples:
  ffd2step lattice part.stl -o lattice.json --points 5 5 5 --bend x:45 --move 2,2,4:0,0,3
  ffd2step lattice part.stl -o lattice.json --degree 3 3 3 --points 6 6 6 --margin 0.05
  ffd2step lattice --from lattice.json -o twisted.json --twist z:30         # deform an existing lattice file
  ffd2step convert part.stl -o part.step --lattice twisted.json
"""

VERIFY_EXAMPLES = """\
examples:
  ffd2step verify part.step --mesh part.stl --lattice lattice.json
  ffd2step verify part.step --mesh part.stl --lattice lattice.json --report check.json
  ffd2step verify part.step --mesh part.stl --lattice lattice.json --patches box --tolerance 1e-9
  ffd2step verify part.step --mesh part-mm.stl --lattice lattice.json --unit mm   # the mesh is in mm
"""

INFO_EXAMPLES = """\
examples:
  ffd2step info part.step
  ffd2step info part.step --json
  ffd2step info part.step --unit in      # lengths in inches, whatever unit the file declares
"""

DEFORMATION_HELP = {
    "twist": ("AXIS:DEGREES", "rotate about AXIS through the box centre, 0 at its minimum to DEGREES at its maximum"),
    "taper": ("AXIS:FACTOR", "scale the other two coordinates about AXIS, 1 at its minimum to FACTOR at its maximum"),
    "bend": ("AXIS:DEGREES", "curl AXIS into an arc of DEGREES (x and y towards z, z towards x)"),
    "move": ("I,J,K:DX,DY,DZ", "move control point [I][J][K] by (DX, DY, DZ) in model units"),
    "noise": ("AMPLITUDE[:SEED]", "move every control point at random, up to AMPLITUDE x box diagonal per coordinate"),
}

#: The new lattice's shape when neither a lattice file nor the option gives it.
DEFAULT_DEGREE = (2, 2, 2)
DEFAULT_POINTS = (4, 4, 4)
DEFAULT_MARGIN = 0.0
#: Subdivisions for ``--method uniform`` when ``--levels`` is not given.
DEFAULT_LEVELS = 2
#: At most this many open components are named one by one in the notes.
LISTED_OPEN_COMPONENTS = 5
#: Exit code for a closed stdout, as a shell reports a process killed by SIGPIPE.
EXIT_PIPE = 128 + int(getattr(signal, "SIGPIPE", 13))


class _Ordered(argparse.Action):
    """Collect every deformation option into one list, in command-line order."""

    def __call__(self, parser, namespace, values, option_string=None):
        items = list(getattr(namespace, "deformations", None) or [])
        items.append((self.dest, values))
        namespace.deformations = items


def _add_lattice_options(p: argparse.ArgumentParser, source: str) -> None:
    """``source``: the option naming a lattice file to use instead of a new one."""
    if source == "--lattice":
        title = "lattice (the identity over the mesh's bounding box, then DEFORMATIONS in order)"
    else:
        title = "lattice (the identity over MESH's bounding box, or the --from file's lattice; then DEFORMATIONS)"
    g = p.add_argument_group(title)
    if source == "--lattice":
        g.add_argument(
            "--lattice",
            metavar="LATTICE.json",
            help="use this lattice file as it is (no --degree, --points, --margin or DEFORMATIONS with it)",
        )
    else:
        g.add_argument(
            "--from",
            dest="source",
            metavar="LATTICE.json",
            help="deform this lattice file's lattice instead of making one for a MESH",
        )
    g.add_argument(
        "--degree",
        nargs=3,
        type=int,
        metavar=("KU", "KV", "KW"),
        help="degrees of a new lattice (default 2 2 2)",
    )
    g.add_argument(
        "--points",
        nargs=3,
        type=int,
        metavar=("NU", "NV", "NW"),
        help="control points per axis of a new lattice (default 4 4 4)",
    )
    g.add_argument(
        "--margin",
        type=float,
        metavar="F",
        help="enlarge a new lattice's box by F x its size on each side (default 0)",
    )
    for kind, (metavar, text) in DEFORMATION_HELP.items():
        g.add_argument(f"--{kind}", dest=kind, action=_Ordered, metavar=metavar, help=text + " (repeatable)")


def _common_options() -> argparse.ArgumentParser:
    """Options every command takes after its name too (defaults suppressed there, so
    the same option before the command is not overwritten)."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="on an error also show the traceback (the exit code stays the same)",
    )
    return p


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ffd2step",
        description="Deform a polygon mesh with a B-spline lattice and write the exact result as a STEP B-rep.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"ffd2step {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="on an error also show the traceback (the exit code stays the same)"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    common = [_common_options()]

    def command(name: str, text: str, examples: str) -> argparse.ArgumentParser:
        return sub.add_parser(
            name,
            help=text,
            description=text[0].upper() + text[1:] + ".",
            epilog=examples,
            parents=common,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )

    p = command("convert", "deform a mesh exactly and write STEP", CONVERT_EXAMPLES)
    p.add_argument("mesh", metavar="MESH", help="the mesh: an STL, OBJ, PLY, OFF or GLB file")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT.step",
        help="the STEP file to write (whole or not at all; NAME.invalid.step if a check fails)",
    )
    _add_lattice_options(p, "--lattice")
    p.add_argument(
        "--frames",
        choices=["skew", "paper"],
        default="skew",
        help="surface frames: skew (lower degree, default) or paper (Table 1)",
    )
    p.add_argument(
        "--patches",
        choices=["region", "box"],
        default="region",
        help="region: one B-spline face per planar region and slab (default); "
        "box: one Bezier patch per knot box, as in the paper",
    )
    p.add_argument(
        "--method",
        choices=["exact", "vertex", "uniform"],
        default="exact",
        help="exact (default); baselines for comparison: vertex (vertices moved, a flat face per "
        "triangle) or uniform (midpoint subdivision --levels times, then vertex)",
    )
    p.add_argument("--levels", type=int, metavar="L", help="subdivisions, with --method uniform only (default 2)")
    p.add_argument("--schema", choices=["AP214", "AP242"], default="AP214", help="STEP schema (default AP214)")
    p.add_argument(
        "--unit",
        choices=["mm", "m", "in"],
        default="mm",
        help="what the mesh's numbers mean, and the file's unit (default mm)",
    )
    p.add_argument("--name", help="STEP product name (default: the mesh file's name)")
    p.add_argument(
        "--report",
        metavar="REPORT.json",
        help="also write counts, notes, checks and timings as JSON (together with the STEP file, or neither)",
    )
    p.add_argument("--no-verify", action="store_true", help="skip reading the file back and checking it")
    p.add_argument(
        "--allow-folded",
        action="store_true",
        help="accept a lattice that folds the mesh over (the result then intersects itself); by default a failure",
    )
    p.add_argument(
        "--require-solid",
        action="store_true",
        help="fail (exit 1, the file kept as NAME.invalid.step) unless every component of the mesh is closed "
        "and becomes one solid",
    )
    p.add_argument(
        "--samples", type=int, default=2000, metavar="N", help="points sampled for the check, at least 1 (default 2000)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress, notes, warnings or summary")

    p = command("lattice", "write a lattice file for a mesh, or deform a lattice file", LATTICE_EXAMPLES)
    p.add_argument(
        "mesh", metavar="MESH", nargs="?", help="the mesh whose bounding box a new lattice spans (or give --from)"
    )
    p.add_argument("-o", "--output", required=True, metavar="LATTICE.json", help="the lattice file to write (JSON)")
    _add_lattice_options(p, "--from")
    p.add_argument("--quiet", action="store_true", help="no summary line")

    p = command("verify", "check a STEP file against the exact deformation of a mesh", VERIFY_EXAMPLES)
    p.add_argument("step", metavar="OUT.step", help="the STEP file to check")
    p.add_argument("--mesh", required=True, metavar="MESH", help="the mesh it was converted from")
    p.add_argument("--lattice", required=True, metavar="LATTICE.json", help="the lattice file it was converted with")
    p.add_argument(
        "--tolerance", type=float, default=1e-7, metavar="REL", help="allowed distance / diagonal (default 1e-7)"
    )
    p.add_argument("--frames", choices=["skew", "paper"], default="skew", help="as given to convert (default skew)")
    p.add_argument(
        "--patches", choices=["region", "box"], default="region", help="as given to convert (default region)"
    )
    p.add_argument(
        "--unit",
        choices=["mm", "m", "in"],
        help="what the mesh's numbers mean: the file is read in this unit (default: the unit the file declares)",
    )
    p.add_argument(
        "--samples", type=int, default=2000, metavar="N", help="points sampled on the mesh, at least 1 (default 2000)"
    )
    p.add_argument("--allow-folded", action="store_true", help="accept a lattice that folds the mesh over")
    p.add_argument("--report", metavar="REPORT.json", help="write the check report as JSON")
    p.add_argument("--quiet", action="store_true", help="say nothing when the check passes")

    p = command("info", "counts, validity, measures and degrees of a STEP file", INFO_EXAMPLES)
    p.add_argument("step", metavar="FILE.step", help="the STEP file")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--unit",
        choices=["mm", "m", "in"],
        help="report lengths in this unit (default: the unit the file declares)",
    )
    return parser


class Progress:
    """A one-line stage display on stderr, only on a terminal and without --quiet."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()

    def __call__(self, stage: str, fraction: float) -> None:
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        done = min(8, round(8 * fraction))
        bar = "#" * done + "." * (8 - done)
        sys.stderr.write(f"\r[{bar}] {stage:<20} {elapsed:6.1f}s")
        sys.stderr.flush()

    def done(self) -> None:
        if self.enabled:
            sys.stderr.write("\r" + " " * 44 + "\r")
            sys.stderr.flush()


def _say(args, text: str) -> None:
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr)


def _make_lattice(args, mesh):
    """The lattice a command's options describe: a lattice file's (``--lattice`` as
    it is, ``--from`` then DEFORMATIONS) or a new one over ``mesh``'s box."""
    from .deform import apply_all, parse

    deformations = [parse(kind, text) for kind, text in (getattr(args, "deformations", None) or [])]
    fixed, source = getattr(args, "lattice", None), getattr(args, "source", None)
    shaped = [f"--{name}" for name in ("degree", "points", "margin") if getattr(args, name, None) is not None]
    if fixed or source:
        if shaped:
            many = len(shaped) > 1
            raise InputError(
                f"{' and '.join(shaped)} {'describe' if many else 'describes'} a new lattice: "
                f"{'they' if many else 'it'} cannot be combined with {'--lattice' if fixed else '--from'}, "
                "which gives the lattice"
            )
        from .lattice_file import read_lattice

        if fixed:
            if deformations:
                raise InputError(
                    "--lattice cannot be combined with deformation options (deform the file's lattice first: "
                    "ffd2step lattice --from LATTICE.json -o NEW.json DEFORMATIONS)"
                )
            return read_lattice(fixed)
        return apply_all(read_lattice(source), deformations)
    from .api import default_lattice

    lat = default_lattice(
        mesh,
        tuple(args.degree or DEFAULT_DEGREE),
        tuple(args.points or DEFAULT_POINTS),
        DEFAULT_MARGIN if args.margin is None else args.margin,
    )
    return apply_all(lat, deformations)


def _check_paths(inputs: list[tuple[str, str | None]], outputs: list[tuple[str, str | None]]) -> None:
    """Before any work: no output is a file the command reads or another output, and
    each can be written (:func:`.atomic.check_writable`). Items are (what, path)."""
    from .atomic import check_writable, same_file

    given_in = [(what, path) for what, path in inputs if path]
    given_out = [(what, path) for what, path in outputs if path]
    for n, (what, path) in enumerate(given_out):
        for source, src in given_in:
            if same_file(path, src):
                raise InputError(f"{path}: {what} names the {source} this command reads; choose another output")
        for other, second in given_out[n + 1 :]:
            if same_file(path, second):
                raise InputError(f"{path}: {what} and {other} name the same file")
    for _, path in given_out:
        check_writable(path)


def _check_samples(args) -> None:
    if args.samples < 1:
        raise InputError(f"--samples must be at least 1, not {args.samples}")


def _topology_notes(mesh) -> tuple[list[str], list[str]]:
    """What the mesh's open components and its non-manifold edges become: (notes on
    open components, notes on edges shared by more than two polygons)."""
    import numpy as np

    from . import polygons as pg

    edges = pg.directed_edges(mesh.indices, mesh.offsets)
    _, inverse, count = np.unique(pg.edge_keys(edges, len(mesh.vertices)), return_inverse=True, return_counts=True)
    uses = count[inverse.ravel()]  # per corner: how many polygons its edge has
    component = mesh.component[pg.polygon_of_corner(mesh.offsets)]
    boundary = np.bincount(component[uses == 1], minlength=mesh.closed.size)
    notes: list[str] = []
    open_components = np.nonzero(~mesh.closed)[0].tolist()
    for c in open_components[:LISTED_OPEN_COMPONENTS]:
        b = int(boundary[c])
        if b:
            why = f"{b} boundary edge{'s' if b != 1 else ''}"
        else:
            why = "no boundary edge, but not every edge joins two of its polygons in opposite directions"
        notes.append(f"component {c} is open: {why}, it becomes a shell, not a solid")
    rest = open_components[LISTED_OPEN_COMPONENTS:]
    if rest:
        notes.append(
            f"{len(rest)} more components are open ({int(boundary[rest].sum())} boundary edges): "
            "each becomes a shell, not a solid"
        )
    shared = int((count > 2).sum())
    if not shared:
        return notes, []
    return notes, [
        f"{shared} edge{'s are' if shared != 1 else ' is'} shared by more than two polygons (non-manifold): "
        "the components meeting there stay separate"
    ]


def cmd_convert(args) -> int:
    from . import api
    from .atomic import OutputSet
    from .mesh import load

    _check_samples(args)
    if args.levels is not None and args.method != "uniform":
        raise InputError(f"--levels only applies to --method uniform (the method is {args.method})")
    if args.levels is not None and args.levels < 0:
        raise InputError(f"--levels must be 0 or more, not {args.levels}")
    _check_paths(
        [("mesh", args.mesh), ("--lattice file", args.lattice)],
        [("-o", args.output), ("--report", args.report)],
    )
    t0 = time.perf_counter()
    progress = Progress(not args.quiet)
    progress("reading mesh", 0.0)  # before the library's own first stage
    mesh = load(args.mesh)
    open_notes, shared_notes = _topology_notes(mesh)
    mesh.report.notes.extend(open_notes + shared_notes)  # so that the report's notes hold them too
    lattice = _make_lattice(args, mesh)
    result = api.convert(
        mesh,
        lattice,
        frames=args.frames,
        patches=args.patches,
        method=args.method,
        levels=DEFAULT_LEVELS if args.levels is None else args.levels,
        name=args.name or Path(args.mesh).stem,
        progress=progress,
    )
    if mesh.report.notes:  # once the input is known to convert: a refused input gets its one error line only
        progress.done()
    for note in mesh.report.notes:
        _say(args, f"ffd2step: note: {note}")
    if result.input_self_intersections:
        progress.done()
        _say(
            args,
            f"ffd2step: warning: the input mesh intersects itself ({result.input_self_intersections} pairs of "
            "triangles cross); so does the result, and CAD checks (FreeCAD's check(True)) will say so",
        )
    if result.folded and (args.allow_folded or args.no_verify):
        progress.done()
        _say(
            args,
            f"ffd2step: warning: the lattice folds the mesh over (Jacobian determinant down to "
            f"{result.fold_min_jacobian:.3g}); the result intersects itself",
        )
    out = Path(args.output)
    invalid = out.with_name(out.stem + ".invalid.step")
    failure = None
    with OutputSet() as outputs:
        # the library writes, checks and names the file inside a temporary directory
        # beside the target; it and the report are renamed together at the end
        step = outputs.directory(out, ".tmp.step") / out.name
        try:
            check = result.write_step(
                step,
                schema=args.schema,
                unit=args.unit,
                verify=not args.no_verify,
                samples=args.samples,
                allow_folded=args.allow_folded,
                progress=progress,
            )
        except VerificationError as exc:
            check = result.check
            failure = f"verification failed: {out}: the read-back check failed ({'; '.join(exc.failures)})"
            step = step.with_name(step.stem + ".invalid.step")
        progress.done()
        stats = result.statistics()
        solid_each = bool(mesh.closed.all()) and stats["solids"] == mesh.closed.size
        if failure is None and args.require_solid and not solid_each:
            why = "; ".join(open_notes) or f"{stats['solids']} solids for {mesh.closed.size} components"
            failure = f"--require-solid: {out}: not one closed solid per component ({why})"
        total = time.perf_counter() - t0
        stats["timings_s"]["total"] = total
        step_bytes = step.stat().st_size if step.exists() else None
        report = {
            **stats,
            "valid": None if check is None else check.valid,
            "max_deviation": None if check is None else check.max_deviation,
            "bbox_diagonal": result.core.image_diagonal,
            "step_bytes": step_bytes,
            "checks": None if check is None else check.as_dict(),
            "verified": failure is None and check is not None,
            "solid_per_component": solid_each,
            "frames": args.frames,
            "schema": args.schema,
            "unit": args.unit,
            "lattice": {
                "degree": list(result.lattice.degree),
                "points": list(result.lattice.counts),
                "folded": result.folded,
                "on_the_mesh": None if result.health is None else result.health.as_dict(),
            },
        }
        if step.exists():
            outputs.move(step, out if failure is None else invalid)
        if args.report:
            try:
                outputs.file(args.report).write_text(json.dumps(report, indent=1) + "\n")
            except OSError as exc:
                raise InputError(
                    f"{args.report}: cannot write the report ({exc.strerror}); {out} is not written either"
                ) from None
        outputs.commit()
    if failure is not None:
        kept = f"; kept as {invalid}" if step_bytes is not None else ""
        print(f"ffd2step: {failure}{kept}", file=sys.stderr)
        return 1
    if not args.quiet:
        dev = "not checked" if check is None else f"max deviation {_deviation(check)}"
        valid = "unchecked" if check is None else ("valid" if check.valid else "INVALID")
        print(
            f"wrote {args.output}: {stats['faces']} faces on {stats['patches']} patches, "
            f"{stats['solids']} solid(s), {stats['shells']} shell(s), {valid}, {dev}, "
            f"{(step_bytes or 0) / 1e3:.1f} kB in {total:.1f} s",
            file=sys.stderr,
        )
    return 0


def _deviation(check, unit: str = "") -> str:
    unit = f" {unit}" if unit else ""
    return f"{check.max_deviation:.2g}{unit} ({check.max_deviation / check.bbox_diagonal:.1e} of diagonal)"


def cmd_lattice(args) -> int:
    from .lattice_file import write_lattice
    from .mesh import load

    if args.mesh and args.source:
        raise InputError("give a MESH (for a new lattice) or --from LATTICE.json (to deform), not both")
    if not args.mesh and not args.source:
        raise InputError("give a MESH to make a lattice for, or --from LATTICE.json to deform a lattice file")
    _check_paths([("mesh", args.mesh), ("--from file", args.source)], [("-o", args.output)])
    mesh = load(args.mesh) if args.mesh else None
    lattice = _make_lattice(args, mesh)
    write_lattice(lattice, args.output)
    _say(
        args,
        f"wrote {args.output}: degree {' '.join(map(str, lattice.degree))}, "
        f"{'x'.join(map(str, lattice.counts))} control points",
    )
    return 0


def cmd_verify(args) -> int:
    from . import core
    from .atomic import atomic_write_text
    from .folds import image_health
    from .lattice_file import read_lattice
    from .mesh import load
    from .occ_impl.step import read_step_as
    from .verify import check_shape

    _check_samples(args)
    if not args.tolerance > 0:
        raise InputError(f"--tolerance must be positive, not {args.tolerance}")
    _check_paths(
        [("STEP file", args.step), ("mesh", args.mesh), ("lattice file", args.lattice)],
        [("--report", args.report)],
    )
    mesh = load(args.mesh)
    lattice = read_lattice(args.lattice)
    health = image_health(mesh, lattice, core.check_inside(mesh, lattice))
    if health.collapsed:
        raise InputError(f"the lattice collapses input polygon {health.collapse_polygon}: its image has no area")
    result = core.deform(mesh, lattice, args.frames, args.patches)
    shape, unit = read_step_as(args.step, args.unit)
    rep = check_shape(
        shape,
        result,
        samples=args.samples,
        tolerance=args.tolerance,
        health=health,
        allow_folded=args.allow_folded,
    )
    if args.report:
        atomic_write_text(args.report, json.dumps({**rep.as_dict(), "unit": unit.value}, indent=1) + "\n")
    if rep.passed:
        _say(
            args,
            f"{args.step}: OK ({rep.faces} faces, {rep.solids} solid(s), valid, "
            f"max deviation {_deviation(rep, unit.value)})",
        )
        return 0
    for f in rep.failures:
        print(f"{args.step}: {f}", file=sys.stderr)
    return 1


def cmd_info(args) -> int:
    from .occ_impl import facts
    from .occ_impl.step import read_step_as

    shape, unit = read_step_as(args.step, args.unit)
    f = facts(shape)
    u = unit.value
    if args.json:
        print(json.dumps({**f.as_dict(), "unit": u}, indent=1))
    else:
        (x0, y0, z0), (x1, y1, z1) = f.bbox
        print(f"{args.step}")
        print(f"  faces {f.faces}, shells {f.shells}, solids {f.solids}, free edges {f.free_edges}")
        print(f"  valid {'yes' if f.valid else 'NO'}")
        print(f"  unit {u}" + ("" if args.unit else " (as the file declares)"))
        print(f"  area {f.area:.10g} {u}^2, volume {f.volume:.10g} {u}^3")
        print(f"  bounding box ({x0:.6g}, {y0:.6g}, {z0:.6g}) - ({x1:.6g}, {y1:.6g}, {z1:.6g}) {u}")
        print(f"  surface degrees {', '.join(f'{k}: {v}' for k, v in f.degrees.items())}")
    return 0


COMMANDS = {"convert": cmd_convert, "lattice": cmd_lattice, "verify": cmd_verify, "info": cmd_info}


def _terminate(signum, frame):
    raise KeyboardInterrupt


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


def _failure(exc: Exception) -> tuple[int, str]:
    """The exit code and the one line for an exception a command raised."""
    if isinstance(exc, VerificationError):
        return 1, f"verification failed: {exc}"
    if isinstance(exc, InternalError):
        return 3, f"internal error: {exc} (a bug in ffd2step: please report it with the input)"
    if isinstance(exc, Ffd2stepError):
        return 2, f"error: {exc}"
    if isinstance(exc, OSError) and exc.strerror:  # the system refused (disk full, permissions): not a bug
        where = f"{exc.filename}: " if exc.filename else ""
        return 2, f"error: {where}{exc.strerror}"
    return 3, f"internal error: {type(exc).__name__}: {exc} (run with --debug for a traceback)"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = bool(getattr(args, "debug", False))
    signal.signal(signal.SIGTERM, _terminate)
    try:
        code = COMMANDS[args.command](args)
        sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
        return code
    except BrokenPipeError:
        return _closed_pipe()
    except KeyboardInterrupt:
        print("ffd2step: interrupted; no output written", file=sys.stderr)
        return 130
    except Exception as exc:
        code, line = _failure(exc)
        try:
            if debug:
                traceback.print_exc()
            print(f"ffd2step: {line}", file=sys.stderr)
        except BrokenPipeError:
            return _closed_pipe()
        return code


if __name__ == "__main__":
    sys.exit(main())
