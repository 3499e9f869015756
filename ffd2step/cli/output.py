"""What the command line says: its progress display, and when a command fails, the
line it says and the code it exits with: the one map from an exception to an exit
code and a line (:data:`FAILURES`), used by the commands in this process and,
through :func:`.batch.convert_many`, by a batch's workers for each mesh.

Exit codes (:class:`.errors.ExitCode`): 0 success; 1 a verification failed (``FAILED``);
2 bad input or usage (``BAD_INPUT``); 3 an internal error (``INTERNAL``); 128 + the
signal when stopped by one (130 SIGINT, 143 SIGTERM, 141 a closed pipe).

Owns: :data:`FAILURES`, :func:`failure`, :func:`said`, :data:`SIZE_HINTS`, the options
named for a conflict of settings (:data:`LATTICE_OPTIONS`), a line's settings said as
options (:data:`OPTIONS`, :func:`spoken`), and the progress display (:class:`Progress`).
Layer ``cli``: may import every layer.
"""

from __future__ import annotations

import signal
import sys
import time

from ..errors import (
    DeformationError,
    ExitCode,
    Ffd2stepError,
    InternalError,
    SettingsConflictError,
    SizeError,
    VerificationError,
)
from ..lines import Line, Setting

#: Exit code for a closed stdout, as a shell reports a process killed by SIGPIPE.
EXIT_PIPE = 128 + int(getattr(signal, "SIGPIPE", 13))

#: What to do about a job too large for the memory (:class:`.errors.SizeError`), by its kind.
SIZE_HINTS = {
    "lattice": "give fewer control points (--points)",
    "subdivision": "give fewer --levels",
    "faces": "give fewer control points (--points), or convert a smaller part of the mesh",
}


#: The option that gives the lattice, by the setting's name (:class:`.errors.SettingsConflictError`).
LATTICE_OPTIONS = {"lattice": "--lattice", "source": "--from"}


#: The option of a setting a library line names (:class:`.lines.Line`), by the
#: setting's name; one not listed is ``--`` and its name with dashes.
OPTIONS = {"unit": "--unit", "method": "--method", "require_solid": "--require-solid", "allow_folded": "--allow-folded"}


def _option(setting: Setting) -> str:
    """A setting a line names, as the option that gives it (with its value)."""
    flag = OPTIONS.get(setting.name, "--" + setting.name.replace("_", "-"))
    return flag if setting.value is None else f"{flag} {setting.value}"


def spoken(text: str) -> str:
    """A library line (a note, a warning, a failure) as the command line says it: each
    setting it names said as its option (``unit m`` -> ``--unit m``)."""
    return text.said(_option) if isinstance(text, Line) else text


def _conflict(exc: SettingsConflictError) -> str:
    """The line for settings given together that cannot be, naming their options."""
    if exc.given == ("deformations",):
        return (
            f"{LATTICE_OPTIONS[exc.other]} cannot be combined with deformation options (deform the file's lattice "
            "first: ffd2step lattice --from LATTICE.json -o NEW.json DEFORMATIONS)"
        )
    shaped = [f"--{name}" for name in exc.given]
    many = len(shaped) > 1
    return (
        f"{' and '.join(shaped)} {'describe' if many else 'describes'} a new lattice: "
        f"{'they' if many else 'it'} cannot be combined with {LATTICE_OPTIONS[exc.other]}, which gives the lattice"
    )


def _text(exc: BaseException) -> str:
    """An error's line, a :class:`.lines.Line` where it was raised with one (so that
    its settings are said as options)."""
    return exc.args[0] if len(exc.args) == 1 and isinstance(exc.args[0], Line) else str(exc)


def _system(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror}"


#: (exception kind, exit code, its line), the first kind that matches; an OSError
#: counts only with the system's reason (disk full, permissions: not a bug).
FAILURES = (
    (VerificationError, ExitCode.FAILED, lambda exc: f"verification failed: {spoken(exc.args[0] if exc.args else '')}"),
    (
        InternalError,
        ExitCode.INTERNAL,
        lambda exc: f"internal error: {exc} (a bug in ffd2step: please report it with the input)",
    ),
    (SizeError, ExitCode.BAD_INPUT, lambda exc: f"{exc}; {SIZE_HINTS[exc.kind]}"),
    (DeformationError, ExitCode.BAD_INPUT, lambda exc: f"--{exc}"),  # its kind is its option's name
    (SettingsConflictError, ExitCode.BAD_INPUT, _conflict),
    (Ffd2stepError, ExitCode.BAD_INPUT, lambda exc: _text(exc)),
    (OSError, ExitCode.BAD_INPUT, _system),
)


def failure(exc: BaseException, *, traceback_hint: bool = False) -> tuple[int, str]:
    """The exit code and the one line for an exception a command or a conversion
    raised (bad input's line without the ``error:`` it is said with: :func:`said`);
    ``traceback_hint``: an unexpected exception's line says how to see its traceback."""
    for kind, code, line in FAILURES:
        if isinstance(exc, kind) and (kind is not OSError or exc.strerror):
            return code, line(exc)
    hint = " (run with --debug for a traceback)" if traceback_hint else ""
    return ExitCode.INTERNAL, f"internal error: {type(exc).__name__}: {exc}{hint}"


def said(code: int, line: str) -> str:
    """A failure's line as the command line says it after ``ffd2step:``."""
    line = spoken(line)
    return f"error: {line}" if code == ExitCode.BAD_INPUT else line


#: Progress shows an estimate of the time left once this share of the job is done.
ETA_AFTER = 0.05
#: The progress bar's width in characters.
BAR = 8


class Progress:
    """A one-line display on stderr of the stage, the share of the whole job done
    and, once more than :data:`ETA_AFTER` of it is, the time left at the pace so
    far: only on a terminal and without --quiet."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()
        self.fraction = 0.0
        self.width = 0

    def __call__(self, stage: str, fraction: float) -> None:
        if not self.enabled:
            return
        self.fraction = max(self.fraction, min(1.0, fraction))  # never backwards
        elapsed = time.perf_counter() - self.start
        done = min(BAR, int(BAR * self.fraction))
        bar = "#" * done + "." * (BAR - done)
        left = ""
        if ETA_AFTER < self.fraction < 1.0:
            left = f", about {elapsed * (1.0 - self.fraction) / self.fraction:.0f}s left"
        line = f"[{bar}] {int(100 * self.fraction):3d}% {stage:<20} {elapsed:5.1f}s{left}"
        sys.stderr.write("\r" + line.ljust(self.width))
        sys.stderr.flush()
        self.width = max(self.width, len(line))

    def done(self) -> None:
        if self.enabled and self.width:
            sys.stderr.write("\r" + " " * self.width + "\r")
            sys.stderr.flush()
            self.width = 0
