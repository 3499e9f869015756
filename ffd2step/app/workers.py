"""Worker processes: spawned (a forked child would inherit Open CASCADE's thread pool
in an unusable state), dying with their parent on Linux even when it is killed with
SIGKILL, leaving Ctrl-C to the parent. A batch converts its meshes in them
(:mod:`.batch`); a verified conversion computes the input's side of its checks in
one while the file is written and read back (:mod:`.api`).

Owns: :func:`pool`, :func:`busy`. Layer ``app``: may import every layer but ``cli``.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager

#: prctl's option that sends the process a signal when its parent dies (linux/prctl.h).
PR_SET_PDEATHSIG = 1

#: True in a worker while it runs a job that may be interrupted (:func:`busy`).
_busy = False


@contextmanager
def busy() -> Iterator[None]:
    """In a worker, the block during which SIGTERM interrupts the job (it raises
    KeyboardInterrupt there, so its temporaries are removed on the way out)."""
    global _busy
    _busy = True
    try:
        yield
    finally:
        _busy = False


def _terminated(signum, frame):
    """SIGTERM in a worker: interrupt a busy job (:func:`busy`); an idle worker ends at
    once, quietly."""
    if _busy:
        raise KeyboardInterrupt
    os._exit(128 + signum)


class _Fd:
    """A file descriptor handed to a spawned worker: multiprocessing passes it on while
    it starts the process (``reduction.DupFd``), and the worker gets it back."""

    def __init__(self, fd: int):
        self.fd = fd

    def __reduce__(self):
        from multiprocessing.reduction import DupFd

        return _Fd._rebuild, (DupFd(self.fd),)

    @staticmethod
    def _rebuild(duplicate) -> _Fd:
        return _Fd(duplicate.detach())


def _worker_init(parent: int, registry: _Fd | None = None) -> None:
    """In each worker: die with the parent (even on its SIGKILL); leave Ctrl-C and
    SIGHUP to the parent, which stops the workers with SIGTERM (:func:`_terminated`),
    then SIGKILL; announce temporaries where the parent does
    (:func:`.atomic.set_registry`: the supervisor removes them if the worker is killed).

    A parent that died before the prctl sends no signal, and the worker would wait
    for work for ever (its siblings hold the queue open): it ends at once instead."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent:
            os._exit(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C and a closed terminal reach the whole group
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _terminated)
    if registry is not None:
        from ..io import atomic

        atomic.set_registry(registry.fd)


def pool(count: int):
    """``count`` worker processes, spawned (:func:`_worker_init`: they die with this
    one and announce their temporaries where it does): a ``ProcessPoolExecutor``."""
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    from ..io import atomic

    registry = atomic.registry()
    return ProcessPoolExecutor(
        max_workers=count,
        mp_context=get_context("spawn"),
        initializer=_worker_init,
        initargs=(os.getpid(), None if registry is None else _Fd(registry)),
    )


#: What a side process runs: it reads its job from stdin before importing anything
#: (so the parent's write of it does not wait for the imports), dies with its parent,
#: and writes the pickled result to stdout.
_SIDE = """
import os, pickle, signal, sys
job = sys.stdin.buffer.read()
if sys.platform.startswith("linux"):
    import ctypes
    ctypes.CDLL(None).prctl({pdeathsig}, signal.SIGKILL)
    if os.getppid() != {parent}:
        os._exit(1)
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGHUP, signal.SIG_IGN)
path, fn, args = pickle.loads(job[:{head}]), None, None
sys.path[:0] = path
fn, args = pickle.loads(job[{head}:])
out = pickle.dumps(fn(*args), protocol=pickle.HIGHEST_PROTOCOL)
sys.stdout.buffer.write(out)
"""


class SideJob:
    """``fn(*args)`` in a process of its own (a fresh interpreter: nothing of this
    one's state, no Open CASCADE), while this one goes on; :meth:`result` waits for
    it. It dies with this process, and :meth:`stop` (or the end of a ``with`` block)
    ends it early. ``fn`` and
    ``args`` go by pickle (``fn`` by name)."""

    def __init__(self, fn, *args) -> None:
        import pickle
        import subprocess

        path = pickle.dumps(sys.path, protocol=pickle.HIGHEST_PROTOCOL)
        code = _SIDE.format(pdeathsig=PR_SET_PDEATHSIG, parent=os.getpid(), head=len(path))
        self._proc = subprocess.Popen(
            [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        try:
            self._proc.stdin.write(path + pickle.dumps((fn, args), protocol=pickle.HIGHEST_PROTOCOL))
            self._proc.stdin.close()
            self._proc.stdin = None  # written: communicate() only reads
        except BaseException:
            self.stop()
            raise

    def __enter__(self) -> SideJob:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def result(self):
        """The job's value; :class:`SideJobError` where its process failed."""
        import pickle

        out, err = self._proc.communicate()
        if self._proc.returncode != 0:
            lines = err.decode(errors="replace").strip().splitlines()
            raise SideJobError(f"a side process ended with {self._proc.returncode}: {lines[-1] if lines else ''}")
        return pickle.loads(out)

    def stop(self) -> None:
        """End the process, if still running, and wait for it."""
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.communicate()


class SideJobError(RuntimeError):
    """A :class:`SideJob`'s process failed (killed, out of memory, an error in it)."""
