"""Where a deformed CAD part's file departs from its input, face by face and edge by
edge (docs/design.md, "CAD parts"): the faces whose default area integration
(``BRepGProp`` without an epsilon: FreeCAD's ``Area``) is farthest off the adaptive
one, beside the input face's, and the edges whose curve lies farther off a face's
pcurve than the edge's tolerance (``GeomLib_CheckCurveOnSurface``, the test behind
FreeCAD's ``check(True)`` InvalidCurveOnSurface), in the input and in the result,
each result edge placed on an input one's image or not (within twice the input's
largest such distance: the reader may move a loose edge by its gap):

    python scripts/cad_faults.py PART.step [PART.step ...] [--faces N]

Each part under the CAD default lattice twisted 30° about z and bent 20° about x
(the bench's ``cad`` section), its file written and read back as a user's is.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from cad_integration import SETTINGS  # the bench's deformation
from OCP.Adaptor3d import Adaptor3d_CurveOnSurface
from OCP.BRep import BRep_Tool
from OCP.Geom2dAdaptor import Geom2dAdaptor_Curve
from OCP.GeomAdaptor import GeomAdaptor_Curve, GeomAdaptor_Surface
from OCP.GeomLib import GeomLib_CheckCurveOnSurface
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

from ffd2step.app.cad_conversion import convert_part
from ffd2step.occ_impl.cad import part_bounds, read_part
from ffd2step.occ_impl.inspection import area_volume, faces_of, surface_kind
from ffd2step.occ_impl.step import read_step_as

#: The adaptive integration's relative error.
FINE = 1e-10
#: Points along each faulty input edge, mapped, that a result edge's middle is held to.
EDGE_SAMPLES = 2001


def face_errors(shape) -> np.ndarray:
    """(f, 2): per face, the default area integration minus the adaptive one, and the
    adaptive area."""
    out = []
    for f in faces_of(shape):
        coarse, fine = area_volume(f)[0], area_volume(f, FINE)[0]
        out.append((coarse - fine, fine))
    return np.array(out)


def faulty_edges(shape) -> list[tuple[int, float, float, np.ndarray]]:
    """(edge index, largest distance, tolerance, the curve's middle (3,)) of each edge
    whose curve lies farther than its tolerance off one of its faces' pcurves."""
    ancestors = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, ancestors)
    out = []
    for i in range(1, ancestors.Extent() + 1):
        e = TopoDS.Edge_s(ancestors.FindKey(i))
        if BRep_Tool.Degenerated_s(e):
            continue
        curve, (t0, t1), tol = BRep_Tool.Curve_s(e, 0.0, 0.0), BRep_Tool.Range_s(e), BRep_Tool.Tolerance_s(e)
        for f in ancestors.FindFromIndex(i):
            face = TopoDS.Face_s(f)
            pcurve = BRep_Tool.CurveOnSurface_s(e, face, 0.0, 0.0)
            on = Adaptor3d_CurveOnSurface(
                Geom2dAdaptor_Curve(pcurve, t0, t1), GeomAdaptor_Surface(BRep_Tool.Surface_s(face))
            )
            check = GeomLib_CheckCurveOnSurface(GeomAdaptor_Curve(curve, t0, t1), 0.0)
            check.Perform(on)
            if check.IsDone() and check.MaxDistance() > tol:
                p = curve.Value(0.5 * (t0 + t1))
                out.append((i, check.MaxDistance(), tol, np.array([p.X(), p.Y(), p.Z()])))
                break
    return out


def edge_points(shape, index: int) -> np.ndarray:
    """(EDGE_SAMPLES, 3): points along edge ``index`` (1-based, ``TopExp::MapShapes`` order)."""
    ancestors = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, ancestors)
    e = TopoDS.Edge_s(ancestors.FindKey(index))
    curve, (t0, t1) = BRep_Tool.Curve_s(e, 0.0, 0.0), BRep_Tool.Range_s(e)
    return np.array([[p.X(), p.Y(), p.Z()] for p in (curve.Value(t) for t in np.linspace(t0, t1, EDGE_SAMPLES))])


def report(path: Path, faces: int) -> None:
    shape = read_part(path)
    conversion = convert_part(path, settings=SETTINGS)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.step"
        conversion.write_step(out, verify=False)
        back = read_step_as(out)[0]
    bounds = part_bounds(shape)
    diag = float(np.linalg.norm(bounds[1] - bounds[0]))
    given, got = face_errors(shape), face_errors(back)
    area_in, area_out = given[:, 1].sum(), got[:, 1].sum()
    print(
        f"{path.stem}: default area off {abs(given[:, 0].sum()) / area_in:.1e} (input), "
        f"{abs(got[:, 0].sum()) / area_out:.1e} (result)"
    )
    if len(got) == len(given):  # one face per input face: side by side
        kinds = [surface_kind(f) for f in faces_of(shape)]
        for i in np.argsort(-np.abs(got[:, 0]))[:faces]:
            print(
                f"  face {i + 1} ({kinds[i]}): {got[i, 0] / area_out:+.2e} of the area, input {given[i, 0] / area_in:+.2e}"
            )
    faulty_in = faulty_edges(shape)
    mapped = [conversion.lattice.deform(edge_points(shape, i)) for i, *_ in faulty_in]
    faulty_out = faulty_edges(back)
    # the reader may move a loose edge by its gap (the input's, stretched): twice the largest
    slack = 2.0 * max((d for _, d, _, _ in faulty_in), default=0.0) + 1e-6 * diag
    elsewhere = []
    for i, dist, tol, middle in faulty_out:
        near = min((float(np.linalg.norm(m - middle, axis=1).min()) for m in mapped), default=np.inf)
        if near > slack:
            elsewhere.append(f"edge {i} ({dist:.2e} > {tol:.2e}, {near:.2e} from the input's)")
    print(
        f"  edges off their pcurves: input {len(faulty_in)}, result {len(faulty_out)}, "
        f"{len(elsewhere)} of them on no faulty input edge's image"
    )
    for line in elsewhere:
        print("    " + line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("parts", nargs="+", type=Path)
    parser.add_argument("--faces", type=int, default=8, help="faces listed, farthest off first")
    args = parser.parse_args()
    for path in args.parts:
        report(path, args.faces)


if __name__ == "__main__":
    main()
