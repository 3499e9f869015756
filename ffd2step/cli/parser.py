"""The command line's syntax: the parser of ``ffd2step`` and of each of its commands
(one function a command), their help and examples.

Owns: :func:`build_parser`. Layer ``cli``: may import every layer.
"""

from __future__ import annotations

import argparse

from .. import __version__
from ..io.suffixes import MESH_SUFFIXES
from ..settings import DEFAULTS, FrameKind, Method, PatchMode, Schema, Unit
from ..tolerances import CAD_POINT_REL, CHECK_POINT_REL

#: The patch modes a user may ask for ("none" is the baselines' own).
PATCH_MODES = (PatchMode.REGION, PatchMode.BOX)


def _values(choices) -> list[str]:
    """The values of enum members, as argparse's choices."""
    return [c.value for c in choices]


def _choice(p: argparse.ArgumentParser, flag: str, choices, text: str) -> None:
    """An option taking one of ``choices`` (enum members), its default the settings'."""
    p.add_argument(flag, choices=_values(choices), default=getattr(DEFAULTS, flag[2:]).value, help=text)


def _samples(p: argparse.ArgumentParser, text: str) -> None:
    """``--samples N``, how many points a check samples."""
    p.add_argument(
        "--samples", type=int, default=DEFAULTS.samples, metavar="N", help=f"{text} (default {DEFAULTS.samples})"
    )


def _spaced(values) -> str:
    """A default of several values as the option takes them: ``2 2 2``."""
    return " ".join(map(str, values))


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
  ffd2step convert part.step -o bent.step --twist z:30                     # a CAD part (STEP, IGES, BREP): exact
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
  ffd2step lattice part.step -o l.json --twist z:30                         # over a CAD part, as convert makes it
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
  ffd2step info part.iges                # an IGES or BREP part too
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
    for flag, letter, text, default in (
        ("--degree", "K", "degrees of a new lattice", DEFAULTS.degree),
        ("--points", "N", "control points per axis of a new lattice", DEFAULTS.points),
    ):
        # a CAD part's default lattice is a Bezier one (cad_conversion.part_lattice)
        cad = "; a CAD part's: the degree + 1, a Bezier lattice, which splits no face" if flag == "--points" else ""
        g.add_argument(
            flag,
            nargs=3,
            type=int,
            metavar=tuple(letter + axis for axis in "UVW"),
            help=f"{text} (default {_spaced(default)}{cad})",
        )
    g.add_argument(
        "--margin",
        type=float,
        metavar="F",
        help=f"enlarge a new lattice's box by F x its size on each side (default {DEFAULTS.margin:g})",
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
    """The command line's parser: the options of ``ffd2step`` itself, then a
    subparser a command, made by one function each."""
    parser = argparse.ArgumentParser(
        prog="ffd2step",
        description="Deform a polygon mesh or a CAD part (STEP, IGES, BREP) with a B-spline lattice and write "
        "the exact result as a STEP B-rep.",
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

    _convert_parser(command)
    _lattice_parser(command)
    _verify_parser(command)
    _info_parser(command)
    return parser


def _convert_parser(command) -> None:
    """``ffd2step convert``: the mesh or meshes, the output, the lattice, how the patches are made, the checks."""
    p = command("convert", "deform a mesh exactly and write STEP", CONVERT_EXAMPLES)
    p.add_argument(
        "mesh",
        metavar="MESH",
        nargs="+",
        help="the mesh: an STL, OBJ, PLY, OFF or GLB file, or a CAD part: a STEP, IGES or BREP file; several, "
        "or a directory (its mesh files: "
        f"{', '.join(MESH_SUFFIXES)}; where it holds none, its CAD files), convert each into OUTDIR",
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
    _convert_method_options(p)
    _convert_output_options(p)


def _convert_method_options(p: argparse.ArgumentParser) -> None:
    """How ``convert`` makes the surfaces and the file: frames, patches, method, schema, unit, name."""
    _choice(p, "--frames", FrameKind, "surface frames: skew (lower degree, default) or paper (Table 1)")
    _choice(
        p,
        "--patches",
        PATCH_MODES,
        "region: one B-spline face per planar region and slab (default); "
        "box: one Bezier patch per knot box, as in the paper",
    )
    _choice(
        p,
        "--method",
        Method,
        "exact (default); baselines for comparison: vertex (vertices moved, a flat face per "
        "triangle) or uniform (midpoint subdivision --levels times, then vertex)",
    )
    p.add_argument(
        "--levels", type=int, metavar="L", help=f"subdivisions, with --method uniform only (default {DEFAULTS.levels})"
    )
    _choice(p, "--schema", Schema, f"STEP schema (default {DEFAULTS.schema})")
    _choice(
        p,
        "--unit",
        Unit,
        f"what the mesh's numbers mean, and the file's unit (default {DEFAULTS.unit}); a GLB/glTF mesh is in "
        "metres (the glTF specification) and is converted to this unit",
    )
    p.add_argument(
        "--name", help="STEP product name (default: the mesh file's name; a STEP part's products keep their names)"
    )
    p.add_argument(
        "--approximate",
        type=float,
        metavar="TOL",
        help="a CAD part only: fit the faces and edges whose exact images would be above Open CASCADE's degree 25 "
        "to TOL (a length, in the unit), and name them in the report; by default such a part is refused",
    )


def _convert_output_options(p: argparse.ArgumentParser) -> None:
    """What else ``convert`` writes and checks: report, preview, verification, samples, quiet."""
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
    _samples(
        p,
        "points sampled for the check, at least 1 (a mesh's; a CAD part's check samples 12 points per face and 4 "
        "per edge)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress, notes, warnings or summary")


def _lattice_parser(command) -> None:
    """``ffd2step lattice``: a new lattice for a mesh or a box, or a lattice file deformed."""
    p = command("lattice", "write a lattice file for a mesh, or deform a lattice file", LATTICE_EXAMPLES)
    p.add_argument(
        "mesh",
        metavar="MESH",
        nargs="?",
        help="the mesh whose bounding box a new lattice spans, or a CAD part (STEP, IGES, BREP: the lattice convert "
        "makes over it, a Bezier one unless --points is given); or give --from, or --box",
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
    _choice(
        p,
        "--unit",
        Unit,
        f"the unit of the lattice's numbers, as convert's --unit (default {DEFAULTS.unit}): a GLB/glTF MESH's "
        "metres are converted to it; other meshes' numbers are taken as they are",
    )
    p.add_argument("--quiet", action="store_true", help="no summary line")


def _verify_parser(command) -> None:
    """``ffd2step verify``: a STEP file checked against the mesh and lattice it was made from."""
    p = command("verify", "check a STEP file against the exact deformation of a mesh", VERIFY_EXAMPLES)
    p.add_argument("step", metavar="OUT.step", help="the STEP file to check")
    p.add_argument(
        "--mesh", required=True, metavar="MESH", help="the mesh (or CAD part: STEP, IGES, BREP) it was converted from"
    )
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
        help=f"allowed distance / diagonal (default {CHECK_POINT_REL:g}; for a CAD part {CAD_POINT_REL:g})",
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
    _samples(p, "points sampled on the mesh, at least 1 (a CAD part's check samples 12 points per face and 4 per edge)")
    p.add_argument("--allow-folded", action="store_true", help="accept a lattice that folds the mesh over")
    p.add_argument("--report", metavar="REPORT.json", help="write the check report as JSON")
    p.add_argument("--quiet", action="store_true", help="say nothing when the check passes")


def _info_parser(command) -> None:
    """``ffd2step info``: what a STEP file holds."""
    p = command("info", "counts, validity, measures and degrees of a STEP, IGES or BREP file", INFO_EXAMPLES)
    p.add_argument("step", metavar="FILE.step", help="the STEP file (or an IGES or BREP part)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--unit",
        choices=_values(Unit),
        help="report lengths in this unit (default: the unit the file declares)",
    )
