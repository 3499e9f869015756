"""Exceptions. Every failure a user can cause is an :class:`Ffd2stepError` with a
one-line message that says what is wrong and where."""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    """A command's (and a batch mesh's) outcome as an exit status; a signal ends a
    command with 128 + its number instead."""

    OK = 0
    #: a verification failed (the file kept as ``NAME.invalid.step``)
    FAILED = 1
    #: bad input or usage
    BAD_INPUT = 2
    #: an inconsistency inside ffd2step (a bug)
    INTERNAL = 3


class Ffd2stepError(Exception):
    """Base class: bad input or a failed stage, with a one-line message."""


class InputError(Ffd2stepError):
    """The mesh or its file cannot be used."""


class LatticeError(Ffd2stepError):
    """The lattice (or its file) is malformed."""


class DeformationError(LatticeError):
    """A deformation of the control points that cannot be made: ``kind`` (``"twist"``,
    ``"move"``, ...), ``text`` (its arguments as given, or None where they parsed)
    and ``why``. The message names those values; the command line puts its option's
    name in front (:mod:`ffd2step.cli.output`)."""

    def __init__(self, kind: str, text: str | None, why: str):
        super().__init__(f"{kind}{'' if text is None else ' ' + text}: {why}")
        self.kind = kind
        self.text = text
        self.why = why


class SettingsConflictError(InputError):
    """Settings that cannot be given together: ``given``, the names of the settings
    (``"points"``, ``"rotate"``, or ``"deformations"``), with ``other``, the one that
    gives the lattice (``"lattice"``, used as it is, or ``"source"``, deformed)."""

    def __init__(self, given: tuple[str, ...], other: str):
        super().__init__(f"the settings {', '.join(given)} cannot be combined with {other}, which gives the lattice")
        self.given = tuple(given)
        self.other = other


class GeometryError(Ffd2stepError):
    """The core met a configuration it cannot turn into exact geometry."""


class DegreeError(GeometryError):
    """A CAD part's face or edge would have an image above Open CASCADE's largest
    degree (25) under the lattice: found before any composition, naming them."""


class KnotPlaneError(GeometryError):
    """A knot plane of the lattice crosses what cannot be split along it (an edge on
    no face), or Open CASCADE's splitter failed on a part's faces: an image across a
    knot plane is not one polynomial patch."""


class InternalError(Ffd2stepError):
    """An inconsistency inside ffd2step (a bug, never the user's input): exit 3."""


class OccError(Ffd2stepError):
    """Open CASCADE refused an operation (status codes become this)."""


class VerificationError(Ffd2stepError):
    """A round-trip check failed; ``failures`` lists what."""

    def __init__(self, message: str, failures: list[str] | None = None):
        super().__init__(message)
        self.failures = failures or []


class SizeError(InputError):
    """The job would need more memory than the machine has available: ``needed`` and
    ``available`` in bytes, ``what`` the values that make it so (no option names),
    ``kind`` what makes it large: "lattice" (control points), "subdivision" (levels
    of uniform subdivision) or "faces" (the output faces)."""

    def __init__(self, what: str, needed: float, available: float, kind: str):
        super().__init__(f"{what} would need about {_gib(needed)} of memory, and {_gib(available)} are available")
        self.what = what
        self.needed = needed
        self.available = available
        self.kind = kind


class Interrupted(KeyboardInterrupt):
    """A signal (SIGINT, SIGTERM) stopped the command; the process exits with
    128 + ``signum``, as a shell reports a process the signal ended."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _gib(size: float) -> str:
    """A byte count in GiB, three significant digits, with thousands separators."""
    gib = size / 2**30
    return f"{gib:,.0f} GiB" if gib >= 100 else f"{gib:.3g} GiB"
