"""The ``ffd2step`` command's entry point: a small supervisor around :func:`.commands.main`.

Python runs signal handlers between bytecodes only, so while Open CASCADE holds the
interpreter in one long call (a STEP transfer, write or read: up to tens of seconds on
a large part) Ctrl-C and SIGTERM wait for it. So the entry point forks before Open
CASCADE is imported: the child runs the command (``cli.main``, dying with its parent
through ``PR_SET_PDEATHSIG``), the parent only waits. On SIGINT, SIGTERM or SIGHUP the
parent passes the signal on and gives the child :data:`GRACE_S` to end by itself. In
Python code it does at once: it says on a pipe that it is stopping (which gives it
:data:`STOPPING_S` more), removes its temporaries and says so. Otherwise the parent
kills it, removes the temporaries the child and the child's workers announced on the
pipe (:func:`.atomic.set_registry`) and did not retire, and exits 128 + the signal
with one line. A child that dies of a signal of its own (SIGKILL by the kernel when
memory runs out, a crash) gets its temporaries removed and a line too.

``cli.main(argv)`` stays what tests and library users call in-process.

Owns: the entry point :func:`main`, signals, the temporaries of a stopped run. Layer
``cli``: may import every layer.
"""

from __future__ import annotations

import os
import select
import signal
import sys
import time
from collections.abc import Sequence

#: Seconds the command has to end by itself after a signal, before it is killed.
GRACE_S = 0.3
#: Seconds more for a command that heard the signal and is cleaning up (a batch stops
#: its workers, :data:`.batch.WORKER_GRACE_S`, and counts what they wrote).
STOPPING_S = 0.6
#: Seconds to wait, after the command ended, for its workers to close the pipe (they
#: die with it); then its temporaries are removed whatever is still open.
DRAIN_S = 2.0
#: The signals passed on to the command (SIGHUP: the terminal went away).
FORWARDED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: prctl's option that sends the process a signal when its parent dies (linux/prctl.h).
PR_SET_PDEATHSIG = 1


def main(argv: list[str] | None = None) -> int:
    """Run ``ffd2step ARGV`` under the supervisor where the system can fork, and end
    the process with the command's exit code (as the entry point it is: the
    interpreter's teardown would only add time); else run it here and return that."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not hasattr(os, "fork"):
        from .commands import main as command

        return command(argv)
    read, write = os.pipe()
    wake_read, wake_write = os.pipe()  # a byte per signal (SIGCHLD too) wakes the wait
    for fd in (read, wake_read, wake_write):
        os.set_blocking(fd, False)
    caught: list[int] = []
    previous = {signal.SIGCHLD: signal.signal(signal.SIGCHLD, lambda signum, frame: None)}
    for s in FORWARDED:  # one the command was started with ignored stays ignored (nohup, &)
        if signal.getsignal(s) != signal.SIG_IGN:
            previous[s] = signal.signal(s, lambda signum, frame: caught.append(signum))
    wakeup = signal.set_wakeup_fd(wake_write)
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:
        signal.set_wakeup_fd(wakeup)
        for fd in (read, wake_read, wake_write):
            os.close(fd)
        _child(argv, write, parent, previous)  # never returns
    os.close(write)
    code = _supervise(pid, read, wake_read, caught, argv)
    _flush()
    os._exit(code)


def _child(argv: list[str], registry: int, parent: int, previous: dict) -> None:
    """The command, in the forked child; ends the process with its code, at once once
    its output is flushed (what it wrote is closed by then; the interpreter's own
    teardown, Open CASCADE's with it, would only add time)."""
    for s, handler in previous.items():
        signal.signal(s, handler)
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent:  # the supervisor died before the prctl
            os._exit(128 + signal.SIGKILL)
    from ..io import atomic
    from .commands import main as command

    atomic.set_registry(registry)
    try:
        code = command(argv)
    except SystemExit as exc:  # --help, --version, a usage error (argparse has said why)
        code = exc.code
        if code is not None and not isinstance(code, int):
            print(code, file=sys.stderr)
            code = 1
    _flush()
    os._exit(code or 0)


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass


class _Temporaries:
    """What the command announced on the pipe (:mod:`.atomic`): its temporaries still
    there, every temporary ever made, and the targets it renamed temporaries to."""

    def __init__(self) -> None:
        self.live: dict[bytes, None] = {}
        self.made: set[bytes] = set()
        self.published: dict[bytes, None] = {}
        self.stopping = False
        self._rest = b""

    def feed(self, data: bytes) -> None:
        from ..io.atomic import MADE, PUBLISHED, RETIRED, STOPPING

        *messages, self._rest = (self._rest + data).split(b"\0")
        for m in messages:
            kind, path = m[:1], m[1:]
            if kind == MADE:
                self.live[path] = None
                self.made.add(path)
            elif kind == RETIRED:
                self.live.pop(path, None)
            elif kind == PUBLISHED:
                self.published[path] = None
            elif kind == STOPPING:
                self.stopping = True

    def remove_live(self) -> None:
        from ..io.atomic import remove

        for path in reversed(list(self.live)):  # the innermost first
            try:
                remove(os.fsdecode(path))
            except OSError:
                pass
        self.live.clear()

    def written(self) -> list[str]:
        """The targets that exist now, not inside a temporary directory."""
        out = []
        for raw in self.published:
            path = os.fsdecode(raw)
            inside = any(os.fsencode(p) in self.made for p in _parents(path))
            if not inside and os.path.exists(path):
                out.append(path)
        return out


def _parents(path: str) -> list[str]:
    out = []
    while True:
        parent = os.path.dirname(path)
        if parent == path:
            return out
        out.append(parent)
        path = parent


def _drain(fd: int, temps: _Temporaries | None) -> bool:
    """Read what the pipe holds now (into ``temps``, if given); True once every writer
    has closed it."""
    while True:
        try:
            data = os.read(fd, 65536)
        except BlockingIOError:
            return False
        except InterruptedError:
            continue
        if not data:
            return True
        if temps is not None:
            temps.feed(data)


def _supervise(pid: int, fd: int, wake: int, caught: list[int], argv: Sequence[str] = ()) -> int:
    """Wait for the command (pid), passing signals on; its exit code, or 128 + the
    signal that ended it. ``fd``: the announcements; ``wake``: the signals' wake-up
    pipe; ``argv``: the command's arguments (a crash names the damaged STEP files among
    them)."""
    temps = _Temporaries()
    closed, first, deadline, status, killed = False, None, None, None, False
    while status is None:
        if caught and first is None:
            first = caught[0]
            _signal(pid, first)
            deadline = time.monotonic() + GRACE_S
        elif first is not None and len(caught) > 1:
            deadline = time.monotonic()  # asked twice: at once
        if temps.stopping and deadline is not None and len(caught) < 2:
            temps.stopping = False
            deadline = max(deadline, time.monotonic() + STOPPING_S)
        done, code = os.waitpid(pid, os.WNOHANG)
        if done:
            status = code
            break
        if deadline is not None and time.monotonic() >= deadline:
            _signal(pid, signal.SIGKILL)
            status, killed = os.waitpid(pid, 0)[1], True
            break
        timeout = None if deadline is None else max(0.0, deadline - time.monotonic())
        select.select([wake] if closed else [fd, wake], [], [], timeout)
        _drain(wake, None)
        closed = closed or _drain(fd, temps)
    end = time.monotonic() + DRAIN_S
    while not closed and time.monotonic() < end:
        select.select([fd], [], [], max(0.0, end - time.monotonic()))
        closed = _drain(fd, temps)
    os.close(fd)
    os.close(wake)
    temps.remove_live()
    if killed or (first is not None and os.WIFSIGNALED(status) and os.WTERMSIG(status) == first):
        _say(f"ffd2step: {_stopped(first)}; {_written(temps)}")
        return 128 + first
    if os.WIFSIGNALED(status):
        signum = os.WTERMSIG(status)
        if signum == signal.SIGKILL:
            why = "it was killed (SIGKILL: by the system when memory runs out, or by a user)"
        else:
            why = f"it crashed ({signal.Signals(signum).name}; {_crash_cause(argv)})"
        _say(f"ffd2step: the command's process ended before it finished: {why}; {_written(temps)}")
        return 128 + signum
    return os.waitstatus_to_exitcode(status)


def _crash_cause(argv: Sequence[str]) -> str:
    """Why the command may have crashed: the STEP files it named that are damaged
    (:func:`.step_damage.damage`), or else a bug to report."""
    from ..io.step_damage import damage

    found = []
    for arg in argv:
        path = arg.partition("=")[2] if arg.startswith("--") else arg
        if path.lower().endswith((".step", ".stp")) and os.path.isfile(path):
            try:
                why = damage(path)
            except OSError:
                continue
            if why is not None:
                found.append(f"{path} is damaged: {why}")
    if found:
        return "; ".join(found) + "; Open CASCADE's reader crashes on such a file: export it again"
    return "a bug in ffd2step or Open CASCADE: please report it"


def _signal(pid: int, signum: int) -> None:
    try:
        os.kill(pid, signum)
    except ProcessLookupError:
        pass


def _stopped(signum: int) -> str:
    return "interrupted" if signum == signal.SIGINT else f"interrupted by {signal.Signals(signum).name}"


def _written(temps: _Temporaries) -> str:
    written = temps.written()
    if not written:
        return "no output written"
    return f"written before it: {', '.join(written)}"


def _say(line: str) -> None:
    """One line on stderr; on a terminal, over the progress line the killed command left."""
    try:
        start = "\r\x1b[K" if sys.stderr.isatty() else ""
        print(start + line, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # stderr closed
        pass


if __name__ == "__main__":
    sys.exit(main())
