"""The ``ffd2step`` command line: a thin layer over :mod:`ffd2step.api`.

Exit codes: 0 success; 1 a verification failed; 2 bad input or usage;
130 interrupted. Errors are one line on stderr (a traceback only with --debug);
no command leaves a partial file behind.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

from . import __version__
from .errors import Ffd2stepError, InputError, InternalError, VerificationError

EXAMPLES = """\
examples:
  ffd2step convert part.stl -o part.step --twist z:30
  ffd2step convert part.obj -o part.step --degree 2 2 2 --points 6 6 6 --noise 0.02:7 --report part.json
  ffd2step lattice part.stl -o lattice.json --points 5 5 5 --bend x:45 --move 2,2,4:0,0,3
  ffd2step convert part.stl -o part.step --lattice lattice.json --schema AP242 --unit m
  ffd2step convert part.stl -o part.step --twist z:30 --patches box      # the paper's patch per knot box
  ffd2step convert part.stl -o vertex.step --twist z:30 --method vertex  # baseline: vertices moved only
  ffd2step verify part.step --mesh part.stl --lattice lattice.json
  ffd2step info part.step --json
"""

DEFORMATION_HELP = {
    "twist": ("AXIS:DEGREES", "rotate about AXIS through the box centre, 0 at its minimum to DEGREES at its maximum"),
    "taper": ("AXIS:FACTOR", "scale the other two coordinates about AXIS, 1 at its minimum to FACTOR at its maximum"),
    "bend": ("AXIS:DEGREES", "curl AXIS into an arc of DEGREES (x and y towards z, z towards x)"),
    "move": ("I,J,K:DX,DY,DZ", "move control point [I][J][K] by (DX, DY, DZ) in model units"),
    "noise": ("AMPLITUDE[:SEED]", "move every control point at random, up to AMPLITUDE x box diagonal per coordinate"),
}


class _Ordered(argparse.Action):
    """Collect every deformation option into one list, in command-line order."""

    def __call__(self, parser, namespace, values, option_string=None):
        items = list(getattr(namespace, "deformations", None) or [])
        items.append((self.dest, values))
        namespace.deformations = items


def _add_lattice_options(p: argparse.ArgumentParser, with_file: bool) -> None:
    g = p.add_argument_group("lattice (the identity over the mesh's bounding box, then DEFORMATIONS in order)")
    if with_file:
        g.add_argument("--lattice", metavar="LATTICE.json", help="use this lattice file instead")
    g.add_argument(
        "--degree", nargs=3, type=int, metavar=("KU", "KV", "KW"), default=[2, 2, 2], help="degrees (default 2 2 2)"
    )
    g.add_argument(
        "--points",
        nargs=3,
        type=int,
        metavar=("NU", "NV", "NW"),
        default=[4, 4, 4],
        help="control points per axis (default 4 4 4)",
    )
    g.add_argument(
        "--margin",
        type=float,
        default=0.0,
        metavar="F",
        help="enlarge the box by F x its size on each side (default 0)",
    )
    for kind, (metavar, text) in DEFORMATION_HELP.items():
        g.add_argument(f"--{kind}", dest=kind, action=_Ordered, metavar=metavar, help=text + " (repeatable)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ffd2step",
        description="Deform a polygon mesh with a B-spline lattice and write the exact result as a STEP B-rep.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"ffd2step {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "convert",
        help="deform a mesh exactly and write STEP",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("mesh", metavar="MESH", help="STL, OBJ, PLY, OFF or GLB file")
    p.add_argument("-o", "--output", required=True, metavar="OUT.step")
    _add_lattice_options(p, with_file=True)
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
    p.add_argument("--levels", type=int, default=2, metavar="L", help="subdivisions for --method uniform (default 2)")
    p.add_argument("--schema", choices=["AP214", "AP242"], default="AP214", help="STEP schema (default AP214)")
    p.add_argument("--unit", choices=["mm", "m", "in"], default="mm", help="what the mesh's numbers mean (default mm)")
    p.add_argument("--name", help="STEP product name (default: the mesh file's name)")
    p.add_argument("--report", metavar="REPORT.json", help="write counts, checks and timings as JSON")
    p.add_argument("--no-verify", action="store_true", help="skip reading the file back and checking it")
    p.add_argument(
        "--allow-folded",
        action="store_true",
        help="accept a lattice that folds the mesh over (the result then intersects itself); by default a failure",
    )
    p.add_argument("--samples", type=int, default=2000, metavar="N", help="points sampled for the check (default 2000)")
    p.add_argument("--quiet", action="store_true", help="no progress, warnings or summary")

    p = sub.add_parser(
        "lattice",
        help="write a lattice file for a mesh",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("mesh", metavar="MESH")
    p.add_argument("-o", "--output", required=True, metavar="LATTICE.json")
    _add_lattice_options(p, with_file=False)
    p.add_argument("--quiet", action="store_true")

    p = sub.add_parser("verify", help="check a STEP file against the exact deformation of a mesh")
    p.add_argument("step", metavar="OUT.step")
    p.add_argument("--mesh", required=True, metavar="MESH")
    p.add_argument("--lattice", required=True, metavar="LATTICE.json")
    p.add_argument(
        "--tolerance", type=float, default=1e-7, metavar="REL", help="allowed distance / diagonal (default 1e-7)"
    )
    p.add_argument("--frames", choices=["skew", "paper"], default="skew")
    p.add_argument("--patches", choices=["region", "box"], default="region", help="as given to convert")
    p.add_argument("--unit", choices=["mm", "m", "in"], default="mm")
    p.add_argument("--samples", type=int, default=2000, metavar="N")
    p.add_argument("--allow-folded", action="store_true", help="accept a lattice that folds the mesh over")
    p.add_argument("--report", metavar="REPORT.json")
    p.add_argument("--quiet", action="store_true")

    p = sub.add_parser("info", help="counts, validity, measures and degrees of a STEP file")
    p.add_argument("step", metavar="FILE.step")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--unit", choices=["mm", "m", "in"], default="mm", help="unit to report lengths in (default mm)")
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
    from .api import default_lattice
    from .deform import apply_all, parse

    deformations = [parse(kind, text) for kind, text in (getattr(args, "deformations", None) or [])]
    if getattr(args, "lattice", None):
        if deformations:
            raise InputError(
                "--lattice cannot be combined with deformation options "
                "(deform the file's lattice with 'ffd2step lattice')"
            )
        from .lattice_file import read_lattice

        return read_lattice(args.lattice)
    lat = default_lattice(mesh, tuple(args.degree), tuple(args.points), args.margin)
    return apply_all(lat, deformations)


def _check_output_dir(path: str) -> None:
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise InputError(f"{parent}: the output directory does not exist")


def cmd_convert(args) -> int:
    from . import api
    from .atomic import atomic_write_text
    from .mesh import load

    _check_output_dir(args.output)
    if args.report:
        _check_output_dir(args.report)
    t0 = time.perf_counter()
    progress = Progress(not args.quiet)
    progress("reading mesh", 0.0)  # before the library's own first stage
    mesh = load(args.mesh)
    for note in mesh.report.notes:
        _say(args, f"ffd2step: note: {note}")
    lattice = _make_lattice(args, mesh)
    result = api.convert(
        mesh,
        lattice,
        frames=args.frames,
        patches=args.patches,
        method=args.method,
        levels=args.levels,
        name=args.name or Path(args.mesh).stem,
        progress=progress,
    )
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
    failure = None
    try:
        check = result.write_step(
            args.output,
            schema=args.schema,
            unit=args.unit,
            verify=not args.no_verify,
            samples=args.samples,
            allow_folded=args.allow_folded,
            progress=progress,
        )
    except VerificationError as exc:
        failure, check = exc, None
    progress.done()
    stats = result.statistics()
    total = time.perf_counter() - t0
    stats["timings_s"]["total"] = total
    out = Path(args.output)
    written = out if failure is None else out.with_name(out.stem + ".invalid.step")
    report = {
        **stats,
        "valid": None if check is None else check.valid,
        "max_deviation": None if check is None else check.max_deviation,
        "bbox_diagonal": result.core.image_diagonal,
        "step_bytes": written.stat().st_size if written.exists() else None,
        "checks": None if check is None else check.as_dict(),
        "verified": failure is None and check is not None,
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
    if args.report:
        atomic_write_text(args.report, json.dumps(report, indent=1) + "\n")
    if failure is not None:
        print(f"ffd2step: verification failed: {failure}", file=sys.stderr)
        return 1
    if not args.quiet:
        dev = "not checked" if check is None else f"max deviation {_deviation(check)}"
        valid = "unchecked" if check is None else ("valid" if check.valid else "INVALID")
        print(
            f"wrote {args.output}: {stats['faces']} faces on {stats['patches']} patches, "
            f"{stats['solids']} solid(s), {stats['shells']} shell(s), {valid}, {dev}, "
            f"{report['step_bytes'] / 1e3:.1f} kB in {total:.1f} s",
            file=sys.stderr,
        )
    return 0


def _deviation(check) -> str:
    return f"{check.max_deviation:.2g} ({check.max_deviation / check.bbox_diagonal:.1e} of diagonal)"


def cmd_lattice(args) -> int:
    from .lattice_file import write_lattice
    from .mesh import load

    _check_output_dir(args.output)
    mesh = load(args.mesh)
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
    from .occ_impl import read_step
    from .verify import check_shape

    if args.report:
        _check_output_dir(args.report)
    mesh = load(args.mesh)
    lattice = read_lattice(args.lattice)
    health = image_health(mesh, lattice, core.check_inside(mesh, lattice))
    if health.collapsed:
        raise InputError(f"the lattice collapses input polygon {health.collapse_polygon}: its image has no area")
    result = core.deform(mesh, lattice, args.frames, args.patches)
    shape = read_step(args.step, args.unit)
    rep = check_shape(
        shape,
        result,
        samples=args.samples,
        tolerance=args.tolerance,
        health=health,
        allow_folded=args.allow_folded,
    )
    if args.report:
        atomic_write_text(args.report, json.dumps(rep.as_dict(), indent=1) + "\n")
    if rep.passed:
        _say(
            args,
            f"{args.step}: OK ({rep.faces} faces, {rep.solids} solid(s), valid, max deviation {_deviation(rep)})",
        )
        return 0
    for f in rep.failures:
        print(f"{args.step}: {f}", file=sys.stderr)
    return 1


def cmd_info(args) -> int:
    from .occ_impl import facts, read_step

    f = facts(read_step(args.step, args.unit))
    if args.json:
        print(json.dumps(f.as_dict(), indent=1))
    else:
        (x0, y0, z0), (x1, y1, z1) = f.bbox
        print(f"{args.step}")
        print(f"  faces {f.faces}, shells {f.shells}, solids {f.solids}, free edges {f.free_edges}")
        print(f"  valid {'yes' if f.valid else 'NO'}")
        print(f"  area {f.area:.10g} {args.unit}^2, volume {f.volume:.10g} {args.unit}^3")
        print(f"  bounding box ({x0:.6g}, {y0:.6g}, {z0:.6g}) - ({x1:.6g}, {y1:.6g}, {z1:.6g})")
        print(f"  surface degrees {', '.join(f'{k}: {v}' for k, v in f.degrees.items())}")
    return 0


COMMANDS = {"convert": cmd_convert, "lattice": cmd_lattice, "verify": cmd_verify, "info": cmd_info}


def _terminate(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        return COMMANDS[args.command](args)
    except VerificationError as exc:
        print(f"ffd2step: verification failed: {exc}", file=sys.stderr)
        return 1
    except InternalError as exc:
        if args.debug:
            raise
        print(f"ffd2step: internal error: {exc} (a bug in ffd2step: please report it with the input)", file=sys.stderr)
        return 3
    except Ffd2stepError as exc:
        if args.debug:
            raise
        print(f"ffd2step: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ffd2step: interrupted; no output written", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal fault: still one line unless --debug
        if args.debug:
            raise
        print(
            f"ffd2step: internal error: {type(exc).__name__}: {exc} (run with --debug for a traceback)", file=sys.stderr
        )
        return 3


if __name__ == "__main__":
    sys.exit(main())
