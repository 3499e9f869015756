"""What a file made from a CAD part was made from, in its header, and ``verify`` by it
(docs/design.md, "Verification"): the part's record and how it is told from a mesh's;
a part, a lattice or the kind of input other than the recorded one named before Open
CASCADE reads anything, exit 1, as for a mesh; a file that does not say checked by its
geometry with a note."""

from __future__ import annotations

import hashlib
import json
import re
from types import SimpleNamespace

import pytest
from conftest import SAMPLES, older_style, rectangle_to_circle_step

import ffd2step
from ffd2step.app.cad_conversion import verify_part_file
from ffd2step.cli import commands
from ffd2step.errors import VerificationError
from ffd2step.io.lattice_json import read_lattice
from ffd2step.io.provenance import (
    _REQUIRED,
    PartProvenance,
    Provenance,
    from_descriptions,
    header_descriptions,
    lattice_digest,
    part_digest,
    read_provenance,
)

bd = pytest.importorskip("build123d")

CUBE = SAMPLES / "cube.stl"


def _main(*args) -> int:
    return commands.main([*map(str, args), "--quiet"])


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A box converted under a twist (and the lattice of another twist), and the cube
    mesh converted under a lattice of its own."""
    d = tmp_path_factory.mktemp("provenance")
    part, lat, other = d / "box.step", d / "lat.json", d / "other.json"
    bd.export_step(bd.Box(4, 3, 2), str(part))
    for path, twist in ((lat, "z:20"), (other, "z:21")):
        assert _main("lattice", part, "-o", path, "--twist", twist) == 0
    out, report = d / "box-out.step", d / "convert.json"
    assert _main("convert", part, "-o", out, "--lattice", lat, "--report", report) == 0
    mesh_lat, mesh_out = d / "mesh-lat.json", d / "cube-out.step"
    assert _main("lattice", CUBE, "-o", mesh_lat, "--twist", "z:20") == 0
    assert _main("convert", CUBE, "-o", mesh_out, "--lattice", mesh_lat) == 0
    return SimpleNamespace(
        dir=d, part=part, lat=lat, other=other, out=out, report=report, mesh_lat=mesh_lat, mesh_out=mesh_out
    )


def _no_open_cascade_reading(monkeypatch) -> None:
    """Make every read of a STEP file or a part by Open CASCADE a test failure."""

    def refused(*_, **__):
        raise AssertionError("Open CASCADE read a file before the header was compared")

    monkeypatch.setattr("ffd2step.occ_impl.step.read_step_as", refused)
    monkeypatch.setattr("ffd2step.occ_impl.cad.read_part", refused)


def _stderr_lines(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


# --- the record --------------------------------------------------------------------


def test_a_part_file_records_what_it_was_made_from(made, tmp_path):
    """The part's record in the header (the text reader's strings and Open CASCADE's
    agree), in the convert report, the same from run to run."""
    from OCP.APIHeaderSection import APIHeaderSection_MakeHeader
    from OCP.STEPControl import STEPControl_Reader

    got = read_provenance(made.out)
    assert got == PartProvenance(
        version=ffd2step.__version__,
        method="exact",
        part=part_digest(made.part),
        lattice=lattice_digest(read_lattice(made.lat)),
        unit="mm",
    )
    # the part's digest: SHA-256 of its DATA section on (with a tag and its length), not of its header
    data = made.part.read_bytes()
    data = data[data.index(b"DATA;") :]
    tagged = b"".join(len(x).to_bytes(8, "little") + x for x in (b"ffd2step-part/1", data))
    assert got.part == "sha256:" + hashlib.sha256(tagged).hexdigest()[:16]
    assert header_descriptions(made.out.read_text()) == got.descriptions()
    assert got.descriptions() == [
        f"ffd2step version={ffd2step.__version__}",
        "ffd2step method=exact",
        f"ffd2step part={got.part}",
        f"ffd2step lattice={got.lattice}",
        "ffd2step unit=mm",
    ]
    reader = STEPControl_Reader()
    reader.ReadFile(str(made.out))
    header = APIHeaderSection_MakeHeader(reader.StepModel())
    assert [header.DescriptionValue(i).ToCString() for i in range(1, header.NbDescription() + 1)] == got.descriptions()
    assert json.loads(made.report.read_text())["provenance"] == got.as_dict()
    # byte-identical from run to run
    again = tmp_path / made.out.name
    assert _main("convert", made.part, "-o", again, "--lattice", made.lat) == 0
    assert again.read_bytes() == made.out.read_bytes()


def test_a_part_given_as_a_shape_records_nothing(made, tmp_path, capsys):
    """No file, no digest: no record, and verify checks such a file by its geometry,
    with a note (as it does an older-style one)."""
    conversion = ffd2step.convert_part(bd.Box(4, 3, 2).wrapped, read_lattice(made.lat))
    assert conversion.provenance() is None
    out = tmp_path / "shape.step"
    conversion.write_step(out)
    assert read_provenance(out) is None and header_descriptions(out.read_text()) == ["Open CASCADE Model"]
    verified = verify_part_file(out, made.part, read_lattice(made.lat))
    assert verified.passed and verified.provenance is None, verified.failures
    assert verified.notes == (
        "shape.step does not say what it was made from (an older-style file, or one made "
        "from a shape): checked by its geometry alone",
    )
    old = older_style(made.out, tmp_path / "old.step")
    assert commands.main(["verify", str(old), "--mesh", str(made.part), "--lattice", str(made.lat)]) == 0
    assert "old.step: note: old.step does not say what it was made from" in capsys.readouterr().err


def test_records_are_told_apart_by_their_input_key():
    """A part's record has ``part`` where a mesh's has ``mesh``: each reads back as its
    own kind, one with both as none; a reader that knows only the mesh's (its keys
    required) finds a part's incomplete, never a mesh's."""
    part = PartProvenance(
        version="0.1.0",
        method="exact",
        approximate=0.1 + 0.2,
        fitted=(3, 4, 5, 9, 11, 12),
        part="sha256:" + "a" * 16,
        lattice="sha256:" + "b" * 16,
    )
    mesh = Provenance(
        version="0.1.0", method="exact", patches="region", frames="skew", mesh="sha256:" + "c" * 16, lattice="sha256:1"
    )
    assert from_descriptions(part.descriptions()) == part  # the tolerance read back bit for bit
    assert "ffd2step approximate=0.30000000000000004" in part.descriptions()
    assert "ffd2step fitted=3-5,9,11-12" in part.descriptions()
    for bad in ("5-3", "1-99999999", "1,,2", "a"):  # kept as an unknown key, not read as faces
        odd = from_descriptions([s if "fitted=" not in s else f"ffd2step fitted={bad}" for s in part.descriptions()])
        assert odd.fitted == () and ("fitted", bad) in odd.extra
    assert from_descriptions(mesh.descriptions()) == mesh
    assert from_descriptions([*part.descriptions(), f"ffd2step mesh={mesh.mesh}"]) is None
    assert from_descriptions([s for s in part.descriptions() if "lattice=" not in s]) is None
    keys = {s.split()[1].split("=")[0] for s in part.descriptions()}
    assert not set(_REQUIRED) <= keys and "mesh" not in keys
    assert part.as_dict()["part"] == part.part and "mesh" not in part.as_dict()


# --- verify by it -------------------------------------------------------------------


def test_verify_passes_with_the_part_and_lattice_it_was_made_from(made, tmp_path):
    report = tmp_path / "v.json"
    assert _main("verify", made.out, "--mesh", made.part, "--lattice", made.lat, "--report", report) == 0
    data = json.loads(report.read_text())
    assert data["passed"] and data["failures"] == [] and data["notes"] == []
    assert data["provenance"] == read_provenance(made.out).as_dict() and data["unit"] == "mm"


def test_another_lattice_is_named_before_the_work(made, tmp_path, capsys, monkeypatch):
    _no_open_cascade_reading(monkeypatch)
    file_digest, given = read_provenance(made.out).lattice, lattice_digest(read_lattice(made.other))
    line = (
        f"the lattice does not match the one box-out.step was made from (its digest {given}, the file's "
        f"{file_digest}): give the lattice it was converted with"
    )
    with pytest.raises(VerificationError) as err:
        verify_part_file(made.out, made.part, read_lattice(made.other))
    assert err.value.failures == [line]
    report = tmp_path / "v.json"
    args = ["verify", str(made.out), "--mesh", str(made.part), "--lattice", str(made.other)]
    assert commands.main([*args, "--report", str(report)]) == 1
    assert _stderr_lines(capsys) == [line]
    assert json.loads(report.read_text()) == {"passed": False, "failures": [line]}


def test_the_same_part_exported_again_is_the_same_part(made, tmp_path, capsys):
    """Another header (a file name, a time stamp: what a second export of the same
    script changes) is the same part to verify; one number changed in its data is
    another part."""
    text = made.part.read_text()
    stamp = re.search(r"FILE_NAME\('[^']*','[^']*'", text)[0]
    again = tmp_path / "again.step"
    again.write_text(text.replace(stamp, "FILE_NAME('again.step','2031-01-01T00:00:00'", 1))
    assert again.read_bytes() != made.part.read_bytes() and part_digest(again) == part_digest(made.part)
    assert commands.main(["verify", str(made.out), "--mesh", str(again), "--lattice", str(made.lat), "--quiet"]) == 0
    moved = tmp_path / "moved.step"
    point = re.search(r"CARTESIAN_POINT\('[^']*',\(([-0-9.E+]+)", text)
    moved.write_text(text[: point.start(1)] + "7.25" + text[point.end(1) :])
    assert part_digest(moved) != part_digest(made.part)


def test_another_part_is_named_before_the_work(made, tmp_path, capsys, monkeypatch):
    holed = tmp_path / "holed.step"
    bd.export_step(bd.Box(4, 3, 2) - bd.Cylinder(0.5, 2), str(holed))
    _no_open_cascade_reading(monkeypatch)
    recorded = read_provenance(made.out)
    part_line = (
        f"the part does not match the one box-out.step was made from (its digest {part_digest(holed)}, the file's "
        f"{recorded.part}): give the part it was converted with"
    )
    assert commands.main(["verify", str(made.out), "--mesh", str(holed), "--lattice", str(made.lat)]) == 1
    assert _stderr_lines(capsys) == [part_line]
    # both: a line each
    assert commands.main(["verify", str(made.out), "--mesh", str(holed), "--lattice", str(made.other)]) == 1
    lines = _stderr_lines(capsys)
    assert lines[0] == part_line and lines[1].startswith("the lattice does not match the one box-out.step"), lines
    assert len(lines) == 2


def test_a_mesh_file_given_a_part_and_a_part_file_given_a_mesh(made, tmp_path, capsys, monkeypatch):
    """Each says what the file was made from and what to give, exit 1, its report
    saying so; no Open CASCADE read, no crash."""
    _no_open_cascade_reading(monkeypatch)
    mesh_sha = read_provenance(made.mesh_out).mesh
    report = tmp_path / "v.json"
    args = ["verify", str(made.mesh_out), "--mesh", str(made.part), "--lattice", str(made.mesh_lat)]
    assert commands.main([*args, "--report", str(report)]) == 1
    line = (
        f"cube-out.step was made from a mesh, not a CAD part (its header records the mesh's digest {mesh_sha}): "
        "give the mesh it was converted with"
    )
    assert _stderr_lines(capsys) == [line]
    assert json.loads(report.read_text()) == {"passed": False, "failures": [line]}
    part_sha = read_provenance(made.out).part
    line = (
        f"box-out.step was made from a CAD part, not a mesh (its header records the part's digest {part_sha}): "
        "give the part it was converted with"
    )
    assert commands.main(["verify", str(made.out), "--mesh", str(CUBE), "--lattice", str(made.lat)]) == 1
    assert _stderr_lines(capsys) == [line]
    # the lattice is compared all the same
    with pytest.raises(VerificationError) as err:
        ffd2step.verify_file(made.out, CUBE, read_lattice(made.mesh_lat))
    assert err.value.failures[0] == line and len(err.value.failures) == 2
    assert err.value.failures[1].startswith("the lattice does not match the one box-out.step was made from")


def test_an_approximated_part_records_its_tolerance(tmp_path, capsys):
    """A loft whose faces would be above degree 25 under the twist, fitted to 1e-4:
    the tolerance and the fitted faces have keys of their own, and verify holds those
    faces to it (the others to the exact bound) and passes; without the record of
    the faces, every point is held to the exact bound and it fails."""
    src = rectangle_to_circle_step(tmp_path / "loft.step")
    lat, out, report = tmp_path / "lat.json", tmp_path / "out.step", tmp_path / "c.json"
    assert _main("lattice", src, "-o", lat, "--twist", "z:30") == 0
    assert _main("convert", src, "-o", out, "--lattice", lat, "--approximate", "1e-4", "--report", report) == 0
    got = read_provenance(out)
    assert got.approximate == 1e-4 and "ffd2step approximate=0.0001" in header_descriptions(out.read_text())
    assert json.loads(report.read_text())["provenance"]["approximate"] == 1e-4
    fitted = json.loads(report.read_text())["fitted"]
    assert got.fitted and len(got.fitted) == len(fitted)
    (said,) = [d for d in header_descriptions(out.read_text()) if d.startswith("ffd2step fitted=")]
    verified = verify_part_file(out, src, read_lattice(lat))
    assert verified.provenance == got and verified.failures == []
    check = verified.check
    assert 0 < check.fitted_deviation <= 1e-4 and check.max_deviation <= 1e-9 * check.diagonal
    capsys.readouterr()
    assert commands.main(["verify", str(out), "--mesh", str(src), "--lattice", str(lat)]) == 0
    printed = capsys.readouterr().err
    assert f"; {len(got.fitted)} fitted face(s) " in printed and "off, within their tolerance 0.0001)" in printed
    text = out.read_text()
    (tmp_path / "unsaid.step").write_text(text.replace(f"'{said}',", ""))
    assert "fitted=" not in (tmp_path / "unsaid.step").read_text()
    assert verify_part_file(tmp_path / "unsaid.step", src, read_lattice(lat)).failures
