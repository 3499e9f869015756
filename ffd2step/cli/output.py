"""What the command line says when a command fails, and the code it exits with: the
one map from an exception to an exit code and a line (:data:`FAILURES`), used by the
commands in this process and, through :func:`.batch.convert_many`, by a batch's
workers for each mesh.

Exit codes: 0 success (:data:`.conversion.OK`); 1 a verification failed (``FAILED``);
2 bad input or usage (``BAD_INPUT``); 3 an internal error (``INTERNAL``); 128 + the
signal when stopped by one (130 SIGINT, 143 SIGTERM, 141 a closed pipe).

Owns: :data:`FAILURES`, :func:`failure`, :func:`said`, :data:`SIZE_HINTS`. Layer
``cli``: may import every layer.
"""

from __future__ import annotations

import signal

from ..app.conversion import BAD_INPUT, FAILED, INTERNAL
from ..errors import Ffd2stepError, InternalError, SizeError, VerificationError

#: Exit code for a closed stdout, as a shell reports a process killed by SIGPIPE.
EXIT_PIPE = 128 + int(getattr(signal, "SIGPIPE", 13))

#: What to do about a job too large for the memory (:class:`.errors.SizeError`), by its kind.
SIZE_HINTS = {
    "lattice": "give fewer control points (--points)",
    "subdivision": "give fewer --levels",
    "faces": "give fewer control points (--points), or convert a smaller part of the mesh",
}


def _system(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror}"


#: (exception kind, exit code, its line), the first kind that matches; an OSError
#: counts only with the system's reason (disk full, permissions: not a bug).
FAILURES = (
    (VerificationError, FAILED, lambda exc: f"verification failed: {exc}"),
    (
        InternalError,
        INTERNAL,
        lambda exc: f"internal error: {exc} (a bug in ffd2step: please report it with the input)",
    ),
    (SizeError, BAD_INPUT, lambda exc: f"{exc}; {SIZE_HINTS[exc.kind]}"),
    (Ffd2stepError, BAD_INPUT, str),
    (OSError, BAD_INPUT, _system),
)


def failure(exc: BaseException, *, traceback_hint: bool = False) -> tuple[int, str]:
    """The exit code and the one line for an exception a command or a conversion
    raised (bad input's line without the ``error:`` it is said with: :func:`said`);
    ``traceback_hint``: an unexpected exception's line says how to see its traceback."""
    for kind, code, line in FAILURES:
        if isinstance(exc, kind) and (kind is not OSError or exc.strerror):
            return code, line(exc)
    hint = " (run with --debug for a traceback)" if traceback_hint else ""
    return INTERNAL, f"internal error: {type(exc).__name__}: {exc}{hint}"


def said(code: int, line: str) -> str:
    """A failure's line as the command line says it after ``ffd2step:``."""
    return f"error: {line}" if code == BAD_INPUT else line
