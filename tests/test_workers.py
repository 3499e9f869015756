"""The second process of a verified conversion (:class:`ffd2step.app.workers.SideJob`):
the same report as in one process, an error in it computed here instead, and a job
that dies with its parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from conftest import SAMPLES

import ffd2step
from ffd2step.app import api
from ffd2step.app.edits import apply_all, parse
from ffd2step.app.workers import SideJob, SideJobError


def twisted_bracket():
    mesh = ffd2step.load(SAMPLES / "bracket.obj")
    return mesh, apply_all(ffd2step.default_lattice(mesh, (2, 2, 2), (5, 5, 5)), [parse("twist", "z:30")])


def test_a_side_job_returns_its_value_and_says_its_error():
    assert SideJob(np.add, np.arange(3), 1).result().tolist() == [1, 2, 3]
    with pytest.raises(SideJobError, match="ZeroDivisionError"):
        SideJob(divmod, 1, 0).result()


def test_the_input_side_in_a_second_process_gives_the_same_report(tmp_path, monkeypatch):
    mesh, lat = twisted_bracket()
    reports = []
    for start in (10**9, 0):  # never, always
        monkeypatch.setattr(api, "SIDE_CHECKS_FROM", start)
        started: list = []
        monkeypatch.setattr(api, "SideJob", lambda *a, seen=started: seen.append(a) or SideJob(*a))
        rep = ffd2step.convert(mesh, lat).write_step(tmp_path / f"b{start}.step", samples=300)
        assert rep.passed, rep.failures
        assert len(started) == (start == 0)
        reports.append(rep.as_dict())
        again, _ = ffd2step.verify_file(tmp_path / f"b{start}.step", mesh, lat, samples=300)
        assert len(started) == 2 * (start == 0)  # verify's read-back too
        reports.append({**again.as_dict(), "provenance": None, "notes": None})
    assert reports[0] == reports[2] and reports[1] == reports[3]


def test_a_failed_side_job_is_done_here_instead(tmp_path, monkeypatch):
    mesh, lat = twisted_bracket()
    monkeypatch.setattr(api, "SIDE_CHECKS_FROM", 0)
    monkeypatch.setattr(api, "SideJob", lambda fn, *a: SideJob(divmod, 1, 0))
    rep = ffd2step.convert(mesh, lat).write_step(tmp_path / "b.step", samples=300)
    assert rep.passed and rep.input_volume is not None and rep.input_planes_checked > 0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux only")
def test_a_side_job_dies_with_its_parent_on_sigkill(tmp_path):
    pid_file = tmp_path / "pid"
    parent = subprocess.Popen(
        [
            sys.executable,
            "-c",
            textwrap.dedent(f"""
                import time
                from ffd2step.app.workers import SideJob
                job = SideJob(time.sleep, 120)
                open({str(pid_file)!r}, "w").write(str(job._proc.pid))
                time.sleep(120)
            """),
        ],
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    deadline = time.monotonic() + 60
    while not (pid_file.exists() and pid_file.read_text()) and time.monotonic() < deadline:
        time.sleep(0.1)
    child = int(pid_file.read_text())
    os.kill(child, 0)  # running
    parent.send_signal(signal.SIGKILL)
    parent.wait(timeout=30)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    with pytest.raises(ProcessLookupError):
        os.kill(child, 0)
