"""Files that appear whole or not at all: write beside the target, then rename; and
the checks an output path gets before any work is done for it.

Temporaries are named ``.TARGET.ffd2step-HOST-PID-RANDOM SUFFIX`` (:func:`new_temporary`):
HOST tells this machine's processes (host name and PID namespace) from another's that
shares the directory, PID is the process that made it. A run that makes a temporary in
a directory first removes the temporaries there whose owner is dead (:func:`sweep`):
those a SIGKILL left behind. Nothing else of a directory is touched.

A process may also announce its temporaries on a pipe (:func:`set_registry`; the
command line's supervisor listens, :mod:`.supervisor`): each is announced before it is
made and retired once it is renamed or removed, so that whoever kills the process can
remove what it left.

Owns: whole-or-nothing writes, temporaries, output path checks. Layer ``io``: may import
base, ``geometry`` and ``io``.
"""

from __future__ import annotations

import hashlib
import os
import re
import secrets
import shutil
import socket
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputError

#: What a temporary's name holds after ``.TARGET``: host tag, owner's PID, random part.
TEMPORARY_NAME = re.compile(r"^\..+\.ffd2step-(?P<host>[0-9a-f]{8})-(?P<pid>\d+)-[0-9a-f]{8}(\.[\w.]+)?$")

#: Announcements on the registry pipe: made (before it exists), retired (after it is
#: renamed away or removed), and a target a temporary was renamed to; and "stopping"
#: (no path): the process heard a signal and is cleaning up. Each message is one
#: ``write`` of a kind byte, the absolute path and a NUL (no path holds a NUL), so
#: that messages of several processes on one pipe never mix (POSIX: a write of at most
#: PIPE_BUF bytes to a pipe is atomic).
MADE, RETIRED, PUBLISHED, STOPPING = b"+", b"-", b"=", b"!"

_registry: int | None = None
_swept: set[Path] = set()


def host_tag() -> str:
    """8 hex digits naming this machine and PID namespace: a temporary with another
    tag may belong to a live process that this one cannot see."""
    try:
        namespace = str(os.stat("/proc/self/ns/pid").st_ino)
    except OSError:
        namespace = ""
    return hashlib.sha1(f"{socket.gethostname()}/{namespace}".encode()).hexdigest()[:8]


_HOST = host_tag()


def set_registry(fd: int | None) -> None:
    """Announce this process's temporaries on the pipe ``fd`` (None: nowhere)."""
    global _registry
    _registry = fd


def registry() -> int | None:
    """The pipe this process announces its temporaries on, if any."""
    return _registry


def _tell(kind: bytes, path: Path | None) -> None:
    if _registry is None:
        return
    try:
        os.write(_registry, kind + (b"" if path is None else os.fsencode(os.path.abspath(path))) + b"\0")
    except OSError:  # the listener is gone (it kills this process too): nothing to tell
        pass


def stopping() -> None:
    """Tell the listener that this process heard a signal and is cleaning up (in
    Python code: it will end soon by itself)."""
    _tell(STOPPING, None)


def owner_alive(pid: int) -> bool:
    """Whether process ``pid`` exists and has not ended (a zombie has ended)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat[stat.rindex(")") + 2 :][:1] not in ("Z", "X")


def leftovers(directory: str | os.PathLike) -> list[Path]:
    """The temporaries in ``directory`` that a process of this machine made and that
    outlived it (:data:`TEMPORARY_NAME`, the owner not :func:`owner_alive`)."""
    out = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return out
    for entry in entries:
        m = TEMPORARY_NAME.match(entry.name)
        if m and m["host"] == _HOST and int(m["pid"]) != os.getpid() and not owner_alive(int(m["pid"])):
            out.append(Path(entry.path))
    return out


def remove(path: str | os.PathLike) -> None:
    """Remove a file or a directory tree, if there is one."""
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except FileNotFoundError:
            pass


def sweep(directory: str | os.PathLike, *, again: bool = False) -> list[Path]:
    """Remove the :func:`leftovers` of ``directory``, once per process and directory
    (``again``: also when done before). Returns what was removed."""
    key = Path(os.path.abspath(directory))
    if key in _swept and not again:
        return []
    _swept.add(key)
    found = leftovers(key)
    for path in found:
        try:
            remove(path)
        except OSError:  # not ours to remove after all (permissions): leave it
            pass
    return found


def new_temporary(directory: str | os.PathLike, stem: str, suffix: str = ".tmp", *, is_dir: bool = False) -> Path:
    """Make a fresh temporary file (mode 0600) or directory in ``directory``, named
    ``.STEM.ffd2step-HOST-PID-RANDOM SUFFIX``, after sweeping the directory's
    leftovers; announced before it exists."""
    directory = Path(directory)
    sweep(directory)
    for _ in range(100):
        path = directory / f".{stem}.ffd2step-{_HOST}-{os.getpid()}-{secrets.token_hex(4)}{suffix}"
        _tell(MADE, path)
        try:
            if is_dir:
                os.mkdir(path, 0o700)
            else:
                os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        except FileExistsError:
            continue
        except BaseException:
            _tell(RETIRED, path)
            raise
        return path
    raise FileExistsError(f"{directory}: no fresh temporary name after 100 tries")


def discard(path: str | os.PathLike) -> None:
    """Remove a temporary (a file or a directory tree), then retire it."""
    remove(path)
    _tell(RETIRED, Path(path))


def match_umask(path: str | os.PathLike) -> None:
    """Give a temporary file (made 0600) the mode a new file would get."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(path, 0o666 & ~mask)


@contextmanager
def temporary_beside(path: str | os.PathLike, suffix: str):
    """Yield a fresh temporary path in ``path``'s directory; it is removed on exit
    unless the caller renamed it away (:func:`publish`)."""
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"{path.parent}: the output directory does not exist")
    tmp = new_temporary(path.parent, path.name, suffix)
    try:
        yield tmp
    finally:
        discard(tmp)


def publish(tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Rename a complete temporary file to its target, with a new file's mode."""
    match_umask(tmp)
    os.replace(tmp, path)
    _tell(PUBLISHED, Path(path))


def atomic_write(path: str | os.PathLike, write: Callable[[Path], object], suffix: str = ".tmp") -> None:
    """``write(tmp)`` a temporary file beside ``path``, then rename it to ``path``:
    the target is whole or untouched (a failing ``write`` leaves no file)."""
    with temporary_beside(path, suffix) as tmp:
        write(tmp)
        publish(tmp, path)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(text))


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether two paths name one file: ``os.path.samefile`` where both exist (hard
    links, symlinks), else equal resolved paths."""
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
    except OSError:
        pass
    return Path(a).resolve() == Path(b).resolve()


def check_suffix(path: str | os.PathLike, suffixes: tuple[str, ...], what: str) -> None:
    """Refuse an output file whose name does not end in one of ``suffixes`` (case
    ignored); ``what`` says what is written there ("-o names the STEP file to
    write"). An existing directory is left to :func:`check_writable`, which says so."""
    path = Path(path)
    if path.is_dir() or path.name.lower().endswith(suffixes):
        return
    ends = " or ".join(suffixes)
    raise InputError(f"{path}: {what}: end its name in {ends}")


def check_writable(path: str | os.PathLike) -> None:
    """Refuse an output path before any work is done on it: its directory must exist
    and take a new file (a temporary is made there and removed again, which also
    catches read-only file systems and /proc, where ``os.access`` says yes to root),
    and the path must not be a directory."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a directory; name an output file")
    parent = path.parent
    if not parent.exists():
        raise InputError(f"{parent.resolve()}: the output directory does not exist")
    if not parent.is_dir():
        raise InputError(f"{parent}: not a directory, so {path.name} cannot be written in it")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{path}: cannot write in the directory {parent.resolve()}")
    try:
        probe = new_temporary(parent, path.name, ".probe")
    except OSError as exc:
        raise InputError(f"{path}: cannot write in the directory {parent.resolve()} ({exc.strerror})") from None
    discard(probe)


class OutputSet:
    """Files that appear together or not at all (a STEP file and its report).

    Each is made under a temporary name beside its target (:meth:`file`, or
    :meth:`directory` for a writer that makes its own temporaries and names the
    file itself); :meth:`commit` renames them all to their targets at the end.
    Leaving the ``with`` block removes every temporary still there, so an error or
    an interrupt before the commit leaves no file; if one rename of the commit fails,
    the targets it already renamed are removed too.
    """

    def __init__(self) -> None:
        self._temps: list[Path] = []
        self._moves: list[tuple[Path, Path]] = []

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, *exc) -> None:
        for tmp in reversed(self._temps):
            discard(tmp)

    def file(self, target: str | os.PathLike, suffix: str = ".tmp") -> Path:
        """A fresh temporary file beside ``target``, renamed to it at the commit."""
        target = Path(target)
        tmp = new_temporary(target.parent, target.name, suffix)
        self._temps.append(tmp)
        self.move(tmp, target)
        return tmp

    def directory(self, target: str | os.PathLike, suffix: str = ".tmp") -> Path:
        """A fresh temporary directory beside ``target`` (removed at the end); say
        with :meth:`move` which file in it becomes which target."""
        target = Path(target)
        tmp = new_temporary(target.parent, target.name, suffix, is_dir=True)
        self._temps.append(tmp)
        return tmp

    def move(self, tmp: str | os.PathLike, target: str | os.PathLike) -> None:
        """Rename ``tmp`` to ``target`` at the commit."""
        self._moves.append((Path(tmp), Path(target)))

    def commit(self) -> None:
        done: list[Path] = []
        try:
            for tmp, target in self._moves:
                match_umask(tmp)
                os.replace(tmp, target)
                done.append(target)
        except BaseException:
            for target in done:
                target.unlink(missing_ok=True)
            raise
        for target in done:
            _tell(PUBLISHED, target)
        self._moves.clear()
