"""Many meshes at once (``convert A B DIR -o OUTDIR``) and progress on a terminal."""

from __future__ import annotations

import json
import os
import pty
import re
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import SAMPLES, processes_in_group

from ffd2step.app.api import STAGE_WEIGHTS, STAGES, fraction_at
from ffd2step.app.batch import (
    BatchInterrupted,
    _file_state,
    _written_files,
    convert_many,
    default_jobs,
    mesh_files,
    plan,
)
from ffd2step.app.conversion import MeshOutcome
from ffd2step.cli import commands, output
from ffd2step.errors import InputError
from ffd2step.settings import Settings

BASE = [sys.executable, "-m", "ffd2step"]


def run(*args, timeout=600):
    return subprocess.run([*BASE, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def on_terminal(*args, timeout=600) -> tuple[int, str]:
    """Run with stderr on a pseudo-terminal: (exit code, everything it showed)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen([*BASE, *map(str, args)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 1.0)
            if ready:
                try:
                    chunk = os.read(master, 4096)
                except OSError:  # the terminal's other end closed: the process ended
                    break
                if not chunk:
                    break
                seen += chunk
            elif proc.poll() is not None:
                break
    finally:
        os.close(master)
    return proc.wait(timeout=60), seen.decode(errors="replace")


def percents(text: str) -> list[int]:
    return [int(p) for p in re.findall(r"\] +(\d+)% ", text)]


@pytest.fixture
def meshes(tmp_path) -> Path:
    d = tmp_path / "in"
    d.mkdir()
    shutil.copy(SAMPLES / "cube.stl", d)
    shutil.copy(SAMPLES / "bracket.obj", d)
    (d / "notes.txt").write_text("not a mesh\n")
    return d


def test_batch_of_a_directory_and_a_file_as_json(tmp_path, meshes):
    out = tmp_path / "out"
    out.mkdir()
    r = run(
        "convert", meshes, SAMPLES / "sphere.stl", "-o", out, "-j", "2", "--json", "--twist", "z:20", "--report", "x"
    )
    assert r.returncode == 0, r.stderr
    lines = [json.loads(line) for line in r.stdout.splitlines()]
    assert sorted(Path(d["mesh"]).name for d in lines) == ["bracket.obj", "cube.stl", "sphere.stl"]
    for d in lines:
        assert set(d) == {"mesh", "output", "status", "faces", "solids", "seconds", "error", "notes", "warnings"}
        assert d["status"] == "ok" and d["error"] is None and d["solids"] == 1 and d["faces"] > 0
    expected = [f"{s}.{e}" for s in ("bracket", "cube", "sphere") for e in ("json", "step")]
    assert sorted(p.name for p in out.iterdir()) == expected
    assert json.loads((out / "cube.json").read_text())["faces"] == 12
    assert r.stderr == ""  # --json instead of the summary


def test_batch_summary_lines_table_and_a_bad_mesh(tmp_path, meshes):
    (meshes / "broken.obj").write_text("v 0 0 0\nf 1 2 3\n")
    out = tmp_path / "out"
    out.mkdir()
    r = run("convert", meshes, "-o", out, "-j", "1", "--no-verify")
    assert r.returncode == 2, r.stderr
    # no deformation: the identity lattice gives the cube's 6 planar faces back
    assert re.search(r"^ok cube\.step: 6 faces, 1 solid, unchecked, [\d.]+ s$", r.stderr, re.M), r.stderr
    assert re.search(r"^FAILED broken\.obj: \S.*$", r.stderr, re.M), r.stderr
    assert re.search(r"^mesh +faces +solids +seconds +status$", r.stderr, re.M), r.stderr
    assert re.search(r"^broken\.obj +- +- +[\d.]+ +bad input$", r.stderr, re.M), r.stderr
    assert "2 of 3 meshes converted" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["bracket.step", "cube.step"]


def test_batch_refuses_before_any_work(tmp_path, meshes):
    out = tmp_path / "out"
    out.mkdir()
    (tmp_path / "cube.obj").write_text((SAMPLES / "bracket.obj").read_text())
    r = run("convert", meshes, tmp_path / "cube.obj", "-o", out)
    assert r.returncode == 2 and "cube" in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr
    r = run("convert", SAMPLES / "cube.stl", SAMPLES / "bracket.obj", "-o", tmp_path / "absent")
    assert r.returncode == 2 and "existing directory" in r.stderr, r.stderr
    r = run("convert", SAMPLES / "cube.stl", "-o", tmp_path / "c.step", "-j", "2")
    assert r.returncode == 2 and "-j 2 applies to several meshes" in r.stderr, r.stderr
    assert list(out.iterdir()) == [] and not (tmp_path / "c.step").exists()
    r = run("convert", SAMPLES / "cube.stl", "-o", out)  # one mesh: a directory is refused, as before
    assert r.returncode == 2 and "is a directory" in r.stderr, r.stderr
    r = run("convert", SAMPLES / "cube.stl", "-o", f"{out}{os.sep}", "--no-verify", "--quiet")
    assert r.returncode == 0 and r.stderr == "" and [p.name for p in out.iterdir()] == ["cube.step"], r.stderr


def test_stage_weights_cover_the_stages_in_order():
    assert list(STAGE_WEIGHTS) == list(STAGES)
    shares = [fraction_at(s) for s in STAGES] + [fraction_at(STAGES[-1], 1.0)]
    assert shares[0] == 0 and shares == sorted(shares) and shares[-1] == pytest.approx(1.0)


def test_batch_helpers(tmp_path, meshes):
    assert [p.name for p in mesh_files([meshes])] == ["bracket.obj", "cube.stl"]
    assert default_jobs() >= 1
    with pytest.raises(InputError, match="existing directory"):
        plan(mesh_files([meshes]), tmp_path / "nowhere")
    jobs = plan(mesh_files([meshes]), tmp_path, reports=True)
    assert [(o.name, r.name) for _, o, r in jobs] == [("bracket.step", "bracket.json"), ("cube.step", "cube.json")]
    o = MeshOutcome(mesh="m.obj", output=None, code=1, error="x")
    assert o.status == "failed" and o.as_dict()["error"] == "x"


def test_batch_exit_code_is_the_worst(monkeypatch, tmp_path, meshes):
    from ffd2step.app import batch

    def fake(jobs, options, *, workers=None, on_done=None, failure):
        outs = [MeshOutcome(mesh=str(m), output=None, code=c, error="e") for (m, _, _), c in zip(jobs, (1, 2))]
        for o in outs:
            on_done(o)
        return outs

    monkeypatch.setattr(batch, "convert_many", fake)
    assert commands.main(["convert", str(meshes), "-o", str(tmp_path), "--quiet"]) == 2


def test_an_interrupt_counts_the_outcomes_not_yet_heard_of(tmp_path):
    """Ctrl-C while one mesh's outcome is being heard of and another's has arrived
    unheard (or its worker stopped after renaming the file into place): both files
    are there, so both count as written."""
    shutil.copy(SAMPLES / "cube.stl", tmp_path / "second.stl")
    jobs = plan([SAMPLES / "cube.stl", tmp_path / "second.stl"], tmp_path)
    heard = []

    def on_done(outcome):
        heard.append(outcome)
        deadline = time.monotonic() + 120
        while not all(out.exists() for _, out, _ in jobs) and time.monotonic() < deadline:
            time.sleep(0.05)
        raise KeyboardInterrupt

    with pytest.raises(BatchInterrupted) as stopped:
        settings = Settings(deformations=(("twist", "z:20"),))
        convert_many(jobs, settings, workers=2, on_done=on_done, failure=output.failure)
    assert len(heard) <= 2
    assert list(stopped.value.written) == [out for _, out, _ in jobs]


def test_the_files_of_a_stopped_batch_are_told_by_the_disk(tmp_path):
    names = ["kept", "replaced", "failed", "heard", "heard_failed", "none"]
    for name in ("kept", "replaced", "heard_failed"):
        (tmp_path / f"{name}.step").write_text("before")
    targets = [(tmp_path / f"{n}.step", tmp_path / f"{n}.invalid.step") for n in names]
    before = [[_file_state(p) for p in pair] for pair in targets]
    new = tmp_path / "new"
    new.write_text("after")
    os.replace(new, tmp_path / "replaced.step")  # a worker's commit, whose outcome was lost
    (tmp_path / "failed.invalid.step").write_text("after")
    (tmp_path / "heard.step").write_text("after")
    (tmp_path / "heard_failed.invalid.step").write_text("after")
    outcomes = [None, None, None]
    outcomes += [MeshOutcome(mesh="m", output=str(p), code=c) for p, c in ((targets[3][0], 0), (targets[4][1], 1))]
    outcomes += [MeshOutcome(mesh="m", output=None, code=2, error="bad")]
    written = _written_files(outcomes, targets, before)
    assert [p.name for p in written] == [
        "replaced.step",
        "failed.invalid.step",
        "heard.step",
        "heard_failed.invalid.step",
    ]


#: Installed in every process of a run: a worker given a mesh named crash* dies of
#: SIGSEGV, as one does inside Open CASCADE.
CRASHING_WORKER = """
import os, signal
import ffd2step.app.batch as batch
_convert_file = batch.convert_file
def convert_file(mesh, *args, **kwargs):
    if os.path.basename(str(mesh)).startswith("crash"):
        os.kill(os.getpid(), signal.SIGSEGV)
    return _convert_file(mesh, *args, **kwargs)
batch.convert_file = convert_file
"""


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_worker_that_crashes_costs_its_file_only(tmp_path, jobs):
    """A worker that dies on one file (SIGSEGV) breaks its pool: the files it was
    running are each tried again alone, the one that crashes again is reported with
    how its worker ended, and every other file converts."""
    src, out, hook = tmp_path / "in", tmp_path / "out", tmp_path / "hook"
    for d in (src, out, hook):
        d.mkdir()
    for name in ("a", "crash", "b", "c"):
        shutil.copy(SAMPLES / "cube.stl", src / f"{name}.stl")
    (hook / "sitecustomize.py").write_text(CRASHING_WORKER)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(hook), os.environ.get("PYTHONPATH")]))}
    r = subprocess.run(
        [*BASE, "convert", src, "-o", f"{out}/", "-j", jobs, "--json"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 3, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["a.step", "b.step", "c.step"], r.stderr
    lines = [json.loads(line) for line in r.stdout.splitlines() if line.strip()]
    crashed = [line for line in lines if line.get("mesh", "").endswith("crash.stl")]
    how = "alone" if jobs == "1" else "twice, once beside others and once alone"  # one worker: no second try
    said = f"the worker process converting it ended (SIGSEGV), {how}"
    assert len(crashed) == 1 and said in crashed[0]["error"], crashed
    assert sum(line["status"] == "ok" for line in lines) == 3, r.stdout


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux only")
def test_workers_die_with_their_parent_on_sigkill(tmp_path, meshes):
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.Popen(
        [*BASE, "convert", meshes, SAMPLES / "sphere.stl", "-o", out, "-j", "2", "--points", "6", "6", "6"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while len(processes_in_group(proc.pid)) < 3 and time.monotonic() < deadline:  # the parent and two workers
        time.sleep(0.2)
    assert len(processes_in_group(proc.pid)) >= 3
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    deadline = time.monotonic() + 30
    while processes_in_group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert processes_in_group(proc.pid) == []


def test_progress_on_a_terminal_rises_within_stages(tmp_path):
    code, seen = on_terminal("convert", SAMPLES / "sphere.stl", "-o", tmp_path / "s.step", "--twist", "z:20")
    assert code == 0, seen
    shown = percents(seen)
    assert shown == sorted(shown) and shown[0] == 0, shown
    within = {int(100 * fraction_at(s, 0.5)) for s in ("writing STEP", "reading back")}
    assert within <= set(shown), (within, shown)  # parts of a stage, not only its start
    assert "reading back" in seen and "checking" in seen and "about" in seen and "s left" in seen
    assert "wrote " in seen


def test_info_and_verify_show_progress_on_a_terminal(tmp_path):
    step, lat = tmp_path / "c.step", tmp_path / "lat.json"
    assert run("lattice", SAMPLES / "cube.stl", "-o", lat, "--twist", "z:20").returncode == 0
    assert run("convert", SAMPLES / "cube.stl", "-o", step, "--lattice", lat).returncode == 0
    code, seen = on_terminal("info", step)
    assert code == 0 and "reading the file" in seen and 25 in percents(seen), seen
    code, seen = on_terminal("verify", step, "--mesh", SAMPLES / "cube.stl", "--lattice", lat)
    assert code == 0 and "checking" in seen and 62 in percents(seen), seen


def test_nothing_of_progress_when_piped_or_quiet(tmp_path):
    r = run("convert", SAMPLES / "cube.stl", "-o", tmp_path / "c.step", "--twist", "z:20")
    assert r.returncode == 0 and "%" not in r.stderr and "\r" not in r.stderr, r.stderr
    code, seen = on_terminal("convert", SAMPLES / "cube.stl", "-o", tmp_path / "d.step", "--quiet")
    assert code == 0 and seen == "", seen
    r = run("info", tmp_path / "c.step")
    assert r.returncode == 0 and r.stderr == "" and "%" not in r.stdout


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_batch_stops_every_worker_and_leaves_no_temporary(tmp_path, signum):
    """Ctrl-C (the whole foreground group) or SIGTERM (the command) while a worker is
    inside Open CASCADE writing the cow: every worker stops within a second (the one
    in Open CASCADE is killed, its temporaries removed), the exit code says which
    signal and the last line what was written."""
    from conftest import shared_mesh

    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.Popen(
        [*BASE, "convert", SAMPLES / "cube.stl", shared_mesh("cow"), "-o", out, "-j", "2"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )

    def writing_cow() -> bool:  # the file inside the cow's temporary directory: writing STEP has begun
        return any(p.is_dir() and any(p.iterdir()) for p in out.glob(".cow.step.*"))

    deadline = time.monotonic() + 300
    while not ((out / "cube.step").exists() and writing_cow()) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert (out / "cube.step").exists() and writing_cow()
    time.sleep(0.5)
    sent = time.monotonic()
    if signum == signal.SIGINT:
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole foreground group
    else:
        os.kill(proc.pid, signal.SIGTERM)  # kill PID: the command only
    _, err = proc.communicate(timeout=120)
    latency = time.monotonic() - sent
    assert proc.returncode == 128 + signum, err
    said = "interrupted" if signum == signal.SIGINT else "interrupted by SIGTERM"
    assert err.splitlines()[-1] == f"ffd2step: {said}; 1 of 2 meshes written", err
    assert "Traceback" not in err
    assert latency < 1.5, latency
    assert [p.name for p in out.iterdir()] == ["cube.step"]
    deadline = time.monotonic() + 30
    while processes_in_group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert processes_in_group(proc.pid) == []


def test_batch_lines_and_json_lines_carry_the_notes(tmp_path):
    (tmp_path / "in").mkdir()
    corners = "".join(f"v {x} {y} {z}\n" for z in (0, 1) for y, x in ((0, 0), (0, 1), (1, 1), (1, 0)))
    sides = "f 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\nf 5 6 7 8\n"  # a unit cube without its bottom
    (tmp_path / "in" / "open.obj").write_text(corners + sides)
    shutil.copy(SAMPLES / "cube.stl", tmp_path / "in")
    out = tmp_path / "out"
    out.mkdir()
    note = "component 0 is open: 4 boundary edges, it becomes a shell, not a solid"
    r = run("convert", tmp_path / "in", "-o", out, "-j", "1", "--no-verify")
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    at = next(n for n, ln in enumerate(lines) if ln.startswith("ok open.step: "))
    assert lines[at + 1] == f"  note: {note}", r.stderr
    r = run("convert", tmp_path / "in", "-o", out, "-j", "1", "--no-verify", "--json")
    assert r.returncode == 0, r.stderr
    by_mesh = {Path(d["mesh"]).name: d for d in map(json.loads, r.stdout.splitlines())}
    assert by_mesh["open.obj"]["notes"] == [note] and by_mesh["cube.stl"]["notes"] == []
    assert by_mesh["open.obj"]["warnings"] == []


def test_one_map_from_an_exception_to_its_exit_code_and_line():
    """The command line and a batch's workers say a failure the same way: one table."""
    from ffd2step.errors import InternalError, SizeError, VerificationError

    cases = [
        (VerificationError("off by 1"), 1, "verification failed: off by 1"),
        (InternalError("x"), 3, "internal error: x (a bug in ffd2step: please report it with the input)"),
        (SizeError("a lattice", 8e9, 1e9, "lattice"), 2, None),
        (InputError("m.obj: no such file"), 2, "m.obj: no such file"),
        (PermissionError(13, "Permission denied", "/x.step"), 2, "/x.step: Permission denied"),
        (OSError("no reason"), 3, "internal error: OSError: no reason"),
        (ValueError("v"), 3, "internal error: ValueError: v"),
    ]
    for exc, code, line in cases:
        got = output.failure(exc)
        assert got[0] == code and (line is None or got[1] == line), (exc, got)
        assert output.said(*got).startswith("error: ") == (code == 2)
    too_large = SizeError("a lattice", 8e9, 1e9, "lattice")
    assert output.failure(too_large)[1].endswith("give fewer control points (--points)")
    assert output.failure(ValueError("v"), traceback_hint=True)[1].endswith("(run with --debug for a traceback)")
