"""How long ``ffd2step convert`` takes to stop on SIGINT and SIGTERM in a given stage,
what it exits with and what it leaves in the output directory.

Each run starts the installed command (``ffd2step``, else ``python -m ffd2step``) with
its stderr on a pseudo-terminal, so that it shows its progress line; once the line
names the stage, it waits ``--after`` seconds, sends the signal to the process it
started (as ``kill PID`` does) and measures the time until that process has ended.

    python scripts/signal_latency.py --mesh ../shared/meshes/fandisk.obj --stage "reading back" \
        --after 2 -- --points 6 8 6 --twist z:30

``--tree DIR`` runs ``python -m ffd2step`` of another checkout instead (``git archive
COMMIT | tar -x -C DIR``), for the same figures before a change.
"""

from __future__ import annotations

import argparse
import os
import pty
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXE = shutil.which("ffd2step")
BASE = [EXE] if EXE else [sys.executable, "-m", "ffd2step"]


def one(
    mesh: str, stage: str, after: float, signum: int, extra: list[str], tree: str | None = None, timeout: float = 900
) -> dict:
    """One run: {"code", "latency_s", "left"} (left: the names in the output directory)."""
    base, env = BASE, None
    if tree:
        base, env = [sys.executable, "-m", "ffd2step"], {**os.environ, "PYTHONPATH": tree}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "part.step"
        master, slave = pty.openpty()
        proc = subprocess.Popen(
            [*base, "convert", mesh, "-o", str(out), *extra],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=slave,
            env=env,
            cwd=tree,
        )
        os.close(slave)
        seen, sent = b"", None
        deadline = time.monotonic() + timeout
        try:
            while time.monotonic() < deadline and proc.poll() is None:
                ready, _, _ = select.select([master], [], [], 0.05)
                if ready:
                    try:
                        seen += os.read(master, 65536)
                    except OSError:
                        break
                if sent is None and stage.encode() in seen:
                    time.sleep(after)
                    sent = time.monotonic()
                    proc.send_signal(signum)
            code = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
            ended = time.monotonic()
        finally:
            os.close(master)
        left = sorted(p.name for p in Path(tmp).iterdir())
    return {"code": code, "latency_s": None if sent is None else ended - sent, "left": left}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", required=True)
    ap.add_argument("--stage", default="reading back", help="the progress stage to signal in")
    ap.add_argument("--after", type=float, default=2.0, help="seconds into the stage")
    ap.add_argument("--signals", nargs="+", default=["SIGINT", "SIGTERM"])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--tree", help="run this checkout's ffd2step (python -m ffd2step, PYTHONPATH=TREE)")
    ap.add_argument("extra", nargs="*", help="convert's options (after --)")
    args = ap.parse_args(argv)
    for name in args.signals:
        for _ in range(args.repeat):
            r = one(args.mesh, args.stage, args.after, getattr(signal, name), args.extra, args.tree)
            latency = "not sent" if r["latency_s"] is None else f"{r['latency_s']:.2f} s"
            print(f"{name:8s} in '{args.stage}' +{args.after:g} s: exit {r['code']}, {latency}, left {r['left']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
