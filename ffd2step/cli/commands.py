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

Owns: the argument parser, one function per command, the progress display. Layer
``cli``: may import every layer.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
import traceback
from pathlib import Path

from .. import __version__
from ..core.baselines import Method
from ..core.result import PatchMode
from ..core.surface_frames import FrameKind
from ..errors import InputError, Interrupted, VerificationError
from ..io.meshes import MESH_SUFFIXES
from ..options import CHECK_SAMPLES, Schema, Unit
from ..tolerances import CHECK_POINT_REL
from .output import EXIT_PIPE, failure, said

#: The patch modes a user may ask for ("none" is the baselines' own).
PATCH_MODES = (PatchMode.REGION, PatchMode.BOX)


def _values(choices) -> list[str]:
    """The values of enum members, as argparse's choices."""
    return [c.value for c in choices]


EXAMPLES = """\
examples:
  ffd2step convert part.stl -o part.step --twist z:30
  ffd2step convert part.obj -o part.step --degree 2 2 2 --points 6 6 6 --noise 0.02:7 --report part.json
  ffd2step lattice part.stl -o lattice.json --points 5 5 5 --bend x:45 --move 2,2,4:0,0,3
  ffd2step lattice --from lattice.json -o twisted.json --twist z:30
  ffd2step lattice part.stl -o rotated.json --rotate 0,10,15 --twist z:30
  ffd2step convert part.stl -o part.step --lattice lattice.json --schema AP242 --unit m
  ffd2step convert part.stl -o part.step --lattice ffd.prm               # a PyGeM FFD parameter file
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
  ffd2step convert part.stl -o part.step --lattice ffd.prm                  # a PyGeM FFD parameter file
  ffd2step convert part.stl -o part.step --twist z:30 --patches box         # the paper's patch per knot box
  ffd2step convert part.stl -o vertex.step --twist z:30 --method vertex     # baseline: vertices moved only
  ffd2step convert part.stl -o fine.step --method uniform --levels 3        # baseline: 3 subdivisions first
  ffd2step convert part.obj -o part.step --bend x:30 --require-solid        # exit 1 unless all closed solids
  ffd2step convert part.stl -o part.step --twist z:30 --preview part.png    # a picture first, then the STEP
  ffd2step convert part.stl -o top.step --box 0,0,20:40,40,30 --rotate 0,0,15 --twist z:30   # a box over the top
  ffd2step convert part.glb -o part.step --json                             # glTF's metres, in mm; one JSON line
  ffd2step convert meshes/ extra.stl -o out/ -j 2 --twist z:30 --report x   # out/<stem>.step and .json each
  ffd2step convert a.stl b.obj -o out/ --json                               # one JSON line per mesh on stdout
"""

LATTICE_EXAMPLES = """\
examples:
  ffd2step lattice part.stl -o lattice.json --points 5 5 5 --bend x:45 --move 2,2,4:0,0,3
  ffd2step lattice part.stl -o lattice.json --degree 3 3 3 --points 6 6 6 --margin 0.05
  ffd2step lattice --from lattice.json -o twisted.json --twist z:30         # deform an existing lattice file
  ffd2step lattice part.stl -o rotated.json --rotate 0,10,15 --twist z:30   # a rotated box, twisted about its own z
  ffd2step lattice -o box.json --box 0,0,0:10,20,5 --rotate 0,0,30 --points 5 5 5   # a given box, no mesh
  ffd2step lattice part.stl -o l.json --twist z:30 --control-net net.step    # the net, to open in FreeCAD
  ffd2step lattice part.stl -o l.json --twist z:30 --preview l.png          # a picture: before and after
  ffd2step lattice --from ffd.prm -o ffd.json                               # a PyGeM FFD parameter file as JSON
  ffd2step lattice part.stl -o ffd.prm --points 3 3 3 --bend x:20           # write PyGeM's .prm (Bezier: degree 2)
  ffd2step convert part.stl -o part.step --lattice twisted.json
"""

VERIFY_EXAMPLES = """\
examples:
  ffd2step verify part.step --mesh part.stl --lattice lattice.json
  ffd2step verify part.step --mesh part.stl --lattice lattice.json --report check.json
  ffd2step verify part.step --mesh part.stl --lattice ffd.prm               # converted with a PyGeM file
  ffd2step verify part.step --mesh part.stl --lattice lattice.json --tolerance 1e-9   # a tighter point bound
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
    "move": ("I,J,K:DX,DY,DZ", "move control point [I][J][K] by (DX, DY, DZ) along the lattice's axes, model units"),
    "noise": ("AMPLITUDE[:SEED]", "move every control point at random, up to AMPLITUDE x box diagonal per coordinate"),
}

LATTICE_AXES = """\
DEFORMATIONS act in the lattice's own frame: AXIS x, y, z are its local axes (those
of --rotate, of a PyGeM box or of a lattice file's frame; the world axes for an
axis-aligned lattice), centres are its box's centre and --move offsets are along
its axes ("--twist z:30" twists about the box's own z axis, through its centre)."""

#: Progress shows an estimate of the time left once this share of the job is done.
ETA_AFTER = 0.05
#: The progress bar's width in characters.
BAR = 8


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
    g = p.add_argument_group(title, LATTICE_AXES)
    if source == "--lattice":
        g.add_argument(
            "--lattice",
            metavar="LATTICE.json|.prm",
            help="use this lattice file as it is (no --degree, --points, --margin or DEFORMATIONS with it): "
            "JSON, or a PyGeM FFD parameter file if it ends in .prm",
        )
    else:
        g.add_argument(
            "--from",
            dest="source",
            metavar="LATTICE.json|.prm",
            help="deform this lattice file's lattice instead of making one for a MESH (JSON, or a PyGeM FFD "
            "parameter file if it ends in .prm)",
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
    g.add_argument(
        "--rotate",
        metavar="X,Y,Z",
        help="rotate a new lattice's box by these angles in degrees about x, y and z (PyGeM's convention: "
        "R = Rx Ry Rz, counter-clockwise), about its origin corner; without --box the box is the mesh's "
        "bounding box in the rotated axes (--rotate=-10,0,0 for a negative first angle)",
    )
    g.add_argument(
        "--box",
        metavar="X,Y,Z:LX,LY,LZ",
        help="a new lattice's box: its origin corner (world coordinates) and its lengths along its own "
        "(with --rotate, the rotated) axes, instead of the mesh's bounding box"
        + ("; no MESH is needed" if source != "--lattice" else "; the mesh may reach outside it (it stays put there)")
        + " (--box=-1,0,0:2,2,2 for a negative first coordinate)",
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
    p.add_argument(
        "mesh",
        metavar="MESH",
        nargs="+",
        help="the mesh: an STL, OBJ, PLY, OFF or GLB file; several, or a directory (its mesh files: "
        f"{', '.join(MESH_SUFFIXES)}), convert each into OUTDIR",
    )
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT.step|OUTDIR",
        help="the STEP file to write, ending in .step or .stp (whole or not at all; NAME.invalid.step if a check "
        "fails); with several meshes or a directory (or OUTDIR/ with a trailing slash), an existing directory "
        "that gets OUTDIR/<stem>.step per mesh",
    )
    p.add_argument(
        "-j",
        "--jobs",
        type=int,
        metavar="N",
        help="with several meshes: convert N at once, each in its own process (default: the number of cores)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="one JSON line per mesh on stdout (mesh, output, status, faces, solids, seconds, error, notes, "
        "warnings) instead of the summary, notes and warnings on stderr (errors are still said there too)",
    )
    _add_lattice_options(p, "--lattice")
    p.add_argument(
        "--frames",
        choices=_values(FrameKind),
        default=FrameKind.SKEW.value,
        help="surface frames: skew (lower degree, default) or paper (Table 1)",
    )
    p.add_argument(
        "--patches",
        choices=_values(PATCH_MODES),
        default=PatchMode.REGION.value,
        help="region: one B-spline face per planar region and slab (default); "
        "box: one Bezier patch per knot box, as in the paper",
    )
    p.add_argument(
        "--method",
        choices=_values(Method),
        default=Method.EXACT.value,
        help="exact (default); baselines for comparison: vertex (vertices moved, a flat face per "
        "triangle) or uniform (midpoint subdivision --levels times, then vertex)",
    )
    p.add_argument("--levels", type=int, metavar="L", help="subdivisions, with --method uniform only (default 2)")
    p.add_argument("--schema", choices=_values(Schema), default=Schema.AP214.value, help="STEP schema (default AP214)")
    p.add_argument(
        "--unit",
        choices=_values(Unit),
        default=Unit.MM.value,
        help="what the mesh's numbers mean, and the file's unit (default mm); a GLB/glTF mesh is in metres "
        "(the glTF specification) and is converted to this unit",
    )
    p.add_argument("--name", help="STEP product name (default: the mesh file's name)")
    p.add_argument(
        "--report",
        metavar="REPORT.json",
        help="also write counts, notes, checks and timings as JSON (together with the STEP file, or neither); "
        "with several meshes OUTDIR/<stem>.json per mesh instead (the value is then not used)",
    )
    p.add_argument(
        "--preview",
        metavar="PREVIEW.png",
        help="first draw the mesh and the lattice's control net, before and after, as a PNG, written before the "
        'conversion starts (one MESH only; needs matplotlib: pip install "ffd2step[preview]")',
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
        "--samples",
        type=int,
        default=CHECK_SAMPLES,
        metavar="N",
        help=f"points sampled for the check, at least 1 (default {CHECK_SAMPLES})",
    )
    p.add_argument("--quiet", action="store_true", help="no progress, notes, warnings or summary")

    p = command("lattice", "write a lattice file for a mesh, or deform a lattice file", LATTICE_EXAMPLES)
    p.add_argument(
        "mesh",
        metavar="MESH",
        nargs="?",
        help="the mesh whose bounding box a new lattice spans (or give --from, or --box)",
    )
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="LATTICE.json|.prm",
        help="the lattice file to write, ending in .json (JSON) or .prm (a PyGeM FFD parameter file: a Bezier "
        "lattice only, --points one more than --degree on every axis, and an axis-aligned or rotated box)",
    )
    _add_lattice_options(p, "--from")
    p.add_argument(
        "--control-net",
        metavar="NET.step",
        help="also write the lattice's control net as a STEP wireframe, to open next to the result "
        "(needs Open CASCADE)",
    )
    p.add_argument(
        "--preview",
        metavar="PREVIEW.png",
        help="also draw MESH (if given) and the lattice's control net, before and after, as a PNG "
        '(needs matplotlib: pip install "ffd2step[preview]")',
    )
    p.add_argument(
        "--unit",
        choices=_values(Unit),
        default=Unit.MM.value,
        help="the unit of the lattice's numbers, as convert's --unit (default mm): a GLB/glTF MESH's metres are "
        "converted to it; other meshes' numbers are taken as they are",
    )
    p.add_argument("--quiet", action="store_true", help="no summary line")

    p = command("verify", "check a STEP file against the exact deformation of a mesh", VERIFY_EXAMPLES)
    p.add_argument("step", metavar="OUT.step", help="the STEP file to check")
    p.add_argument("--mesh", required=True, metavar="MESH", help="the mesh it was converted from")
    p.add_argument(
        "--lattice",
        required=True,
        metavar="LATTICE.json|.prm",
        help="the lattice file it was converted with (JSON, or a PyGeM FFD parameter file if it ends in .prm)",
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=CHECK_POINT_REL,
        metavar="REL",
        help=f"allowed distance / diagonal (default {CHECK_POINT_REL:g})",
    )
    for option, choices in (("--frames", FrameKind), ("--patches", PATCH_MODES)):
        p.add_argument(
            option,
            choices=_values(choices),
            help="no longer used: verify reads what the file was made from in its header and checks it by its "
            "geometry (accepted so that existing scripts run)",
        )
    p.add_argument(
        "--unit",
        choices=_values(Unit),
        help="what the mesh's numbers mean: the file is read in this unit (default: the unit the file declares)",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=CHECK_SAMPLES,
        metavar="N",
        help=f"points sampled on the mesh, at least 1 (default {CHECK_SAMPLES})",
    )
    p.add_argument("--allow-folded", action="store_true", help="accept a lattice that folds the mesh over")
    p.add_argument("--report", metavar="REPORT.json", help="write the check report as JSON")
    p.add_argument("--quiet", action="store_true", help="say nothing when the check passes")

    p = command("info", "counts, validity, measures and degrees of a STEP file", INFO_EXAMPLES)
    p.add_argument("step", metavar="FILE.step", help="the STEP file")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--unit",
        choices=_values(Unit),
        help="report lengths in this unit (default: the unit the file declares)",
    )
    return parser


class Progress:
    """A one-line display on stderr of the stage, the share of the whole job done
    and, once more than :data:`ETA_AFTER` of it is, the time left at the pace so
    far: only on a terminal and without --quiet."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()
        self.fraction = 0.0
        self.width = 0

    def __call__(self, stage: str, fraction: float) -> None:
        if not self.enabled:
            return
        self.fraction = max(self.fraction, min(1.0, fraction))  # never backwards
        elapsed = time.perf_counter() - self.start
        done = min(BAR, int(BAR * self.fraction))
        bar = "#" * done + "." * (BAR - done)
        left = ""
        if ETA_AFTER < self.fraction < 1.0:
            left = f", about {elapsed * (1.0 - self.fraction) / self.fraction:.0f}s left"
        line = f"[{bar}] {int(100 * self.fraction):3d}% {stage:<20} {elapsed:5.1f}s{left}"
        sys.stderr.write("\r" + line.ljust(self.width))
        sys.stderr.flush()
        self.width = max(self.width, len(line))

    def done(self) -> None:
        if self.enabled and self.width:
            sys.stderr.write("\r" + " " * self.width + "\r")
            sys.stderr.flush()
            self.width = 0


def _say(args, text: str) -> None:
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr)


def _make_lattice(args, mesh):
    """The lattice a command's options describe: a lattice file's (``--lattice`` as
    it is, ``--from`` then DEFORMATIONS) or a new one over ``mesh``'s box."""
    from ..app.lattice_setup import make_lattice
    from ..geometry.box_frame import parse_box, parse_triple

    rotate, box = getattr(args, "rotate", None), getattr(args, "box", None)
    return make_lattice(
        mesh,
        fixed=getattr(args, "lattice", None),
        source=getattr(args, "source", None),
        degree=args.degree,
        points=args.points,
        margin=args.margin,
        deformations=getattr(args, "deformations", None) or [],
        rotate=None if rotate is None else parse_triple("--rotate", rotate, what="X,Y,Z (degrees)"),
        box=None if box is None else parse_box(box),
    )


#: What each output option writes, and the endings its name must have.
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


def _check_samples(args) -> None:
    if args.samples < 1:
        raise InputError(f"--samples must be at least 1, not {args.samples}")


def _convert_options(args):
    from ..app.conversion import ConvertOptions
    from ..geometry.box_frame import parse_box, parse_triple

    return ConvertOptions(
        lattice=args.lattice,
        degree=None if args.degree is None else tuple(args.degree),
        points=None if args.points is None else tuple(args.points),
        margin=args.margin,
        rotate=None if args.rotate is None else parse_triple("--rotate", args.rotate, what="X,Y,Z (degrees)"),
        box=None if args.box is None else parse_box(args.box),
        deformations=tuple(getattr(args, "deformations", None) or ()),
        frames=args.frames,
        patches=args.patches,
        method=args.method,
        levels=args.levels,
        schema=args.schema,
        unit=args.unit,
        name=args.name,
        verify=not args.no_verify,
        allow_folded=args.allow_folded,
        require_solid=args.require_solid,
        samples=args.samples,
    )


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
    from ..app.conversion import convert_file

    mesh = args.mesh[0]
    _check_paths(
        [("mesh", mesh), ("--lattice file", args.lattice)],
        [("-o", args.output), ("--report", args.report), ("--preview", args.preview)],
        {"-o": (STEP_SUFFIXES, "the STEP file")},
    )
    if args.json:
        return _convert_one_json(args, mesh)
    if args.preview:  # before the long conversion, so that the user sees it early
        from ..app.preview import check_available
        from ..mesh.clean import load

        check_available()
        polygons = load(mesh, unit=args.unit)
        _write_preview(args, polygons, _make_lattice(args, polygons))
    progress = Progress(not args.quiet)

    def notify(kind: str, text: str) -> None:
        progress.done()
        _say(args, f"ffd2step: {kind}: {text}")

    try:
        outcome = convert_file(
            mesh, args.output, _convert_options(args), report_path=args.report, progress=progress, notify=notify
        )
    finally:
        progress.done()
    if outcome.code:
        print(f"ffd2step: {outcome.error}", file=sys.stderr)
        return outcome.code
    if not args.quiet:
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


def _convert_one_json(args, mesh: str) -> int:
    """``convert MESH -o OUT.step --json``: one JSON line on stdout, as a batch's; an
    error is also said on stderr, as without --json."""
    from ..app.conversion import MeshOutcome, convert_file, strict_json

    t0 = time.perf_counter()
    progress = Progress(not args.quiet)
    try:
        outcome = convert_file(mesh, args.output, _convert_options(args), report_path=args.report, progress=progress)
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
        return f"FAILED {Path(outcome.mesh).name}: {outcome.error}"
    report = outcome.report or {}
    valid = "unchecked" if report.get("checks") is None else ("valid" if report.get("valid") else "INVALID")
    solids = f"{outcome.solids} solid{'' if outcome.solids == 1 else 's'}"
    return f"ok {Path(outcome.output or '').name}: {outcome.faces} faces, {solids}, {valid}, {outcome.seconds:.1f} s"


def _outcome_table(outcomes, seconds: float) -> list[str]:
    """The final table, one row per mesh, and a line with the totals."""
    rows = [("mesh", "faces", "solids", "seconds", "status")]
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
    rate = f", {60 * len(outcomes) / seconds:.2f} meshes per minute" if seconds > 0 else ""
    lines.append(f"{ok} of {len(outcomes)} meshes converted in {seconds:.1f} s{rate}")
    return lines


def _convert_batch(args) -> int:
    from ..app.batch import BatchInterrupted, convert_many, mesh_files, plan
    from ..app.conversion import strict_json

    if args.name:
        raise InputError("--name names one mesh's product: it cannot be given with several meshes")
    meshes = mesh_files(args.mesh)
    jobs = plan(meshes, args.output, reports=bool(args.report))
    _check_paths(
        [("mesh", str(m)) for m in meshes] + [("--lattice file", args.lattice)],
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
                    print(f"  {kind}: {text}", file=sys.stderr, flush=True)
        progress(f"{len(done)}/{len(jobs)} meshes", len(done) / len(jobs))

    try:
        outcomes = convert_many(jobs, _convert_options(args), workers=args.jobs, on_done=finished, failure=failure)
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
    except VerificationError as exc:  # the file was made from another mesh or lattice
        mismatch = exc
    finally:
        progress.done()
    if mismatch is not None:
        if args.report:
            text = strict_json({"passed": False, "failures": mismatch.failures}, indent=1)
            atomic_write_text(args.report, text + "\n")
        for line in mismatch.failures:
            print(line, file=sys.stderr)
        return 1
    if args.report:
        data = {**rep.as_dict(), "unit": unit.value}
        atomic_write_text(args.report, strict_json(data, indent=1) + "\n")
    for note in rep.notes:
        _say(args, f"{args.step}: note: {note}")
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
    from ..occ_impl import facts
    from ..occ_impl.step import read_step_as

    progress = Progress(True)
    try:
        progress("reading the file", 0.0)
        shape, unit = read_step_as(args.step, args.unit, lambda share: progress("reading the file", share / 2))
        progress("checking", 1 / 2)
        f = facts(shape)
    finally:
        progress.done()
    u = unit.value
    if args.json:
        from ..app.conversion import strict_json

        print(strict_json({**f.as_dict(), "unit": u}, indent=1))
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
