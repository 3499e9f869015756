"""Open CASCADE work beside the main thread, in a forked child process.

OCP keeps Python's GIL through every call, so threads cannot overlap two OCCT
computations. A forked child shares the parent's shapes copy-on-write: it can
measure the in-memory shape while the parent writes and reads back the STEP file
(issue 3: the check's reference area and volume cost no wall time on a second
core). Where ``os.fork`` is missing the work runs in place.
"""

from __future__ import annotations

import os
import pickle
import signal
from collections.abc import Callable
from typing import Generic, TypeVar

from ..errors import OccError

T = TypeVar("T")


class Background(Generic[T]):
    """``fn()`` started in a forked child; :meth:`result` waits for its (picklable) value."""

    def __init__(self, fn: Callable[[], T]):
        self._value: T | None = None
        self._pid = 0
        if not hasattr(os, "fork"):
            self._value = fn()
            return
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: compute, send, leave without cleanup of the parent's state
            os.close(read)
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            try:
                data = pickle.dumps((True, fn()))
            except BaseException as exc:  # noqa: BLE001 - everything goes back to the parent
                data = pickle.dumps((False, repr(exc)))
            with os.fdopen(write, "wb") as f:
                f.write(data)
            os._exit(0)
        os.close(write)
        self._pid, self._read = pid, read

    def result(self) -> T:
        if not self._pid:
            return self._value  # type: ignore[return-value]
        with os.fdopen(self._read, "rb") as f:
            data = f.read()
        os.waitpid(self._pid, 0)
        self._pid = 0
        if not data:
            raise OccError("the background measurement died without a result")
        ok, value = pickle.loads(data)
        if not ok:
            raise OccError(f"the background measurement failed: {value}")
        self._value = value
        return value

    def cancel(self) -> None:
        """Stop the child if it still runs (the parent gave up)."""
        if self._pid:
            try:
                os.kill(self._pid, signal.SIGKILL)
                os.waitpid(self._pid, 0)
                os.close(self._read)
            except OSError:
                pass
            self._pid = 0
