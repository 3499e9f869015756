"""Files that appear whole or not at all: write beside the target, then rename; and
the checks an output path gets before any work is done for it."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from .errors import InputError


def match_umask(path: str | os.PathLike) -> None:
    """Give a temporary file (mkstemp makes it 0600) the mode a new file would get."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(path, 0o666 & ~mask)


@contextmanager
def temporary_beside(path: str | os.PathLike, suffix: str):
    """Yield a fresh temporary path in ``path``'s directory; it is removed on exit
    unless the caller renamed it away."""
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"{path.parent}: the output directory does not exist")
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
    finally:
        if tmp.exists():
            tmp.unlink()


def publish(tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Rename a complete temporary file to its target, with a new file's mode."""
    match_umask(tmp)
    os.replace(tmp, path)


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
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=parent)
    except OSError as exc:
        raise InputError(f"{path}: cannot write in the directory {parent.resolve()} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(name)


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
            if tmp.is_dir():
                shutil.rmtree(tmp, ignore_errors=True)
            elif tmp.exists():
                tmp.unlink()

    def file(self, target: str | os.PathLike, suffix: str = ".tmp") -> Path:
        """A fresh temporary file beside ``target``, renamed to it at the commit."""
        target = Path(target)
        fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix, dir=target.parent)
        os.close(fd)
        tmp = Path(name)
        self._temps.append(tmp)
        self.move(tmp, target)
        return tmp

    def directory(self, target: str | os.PathLike, suffix: str = ".tmp") -> Path:
        """A fresh temporary directory beside ``target`` (removed at the end); say
        with :meth:`move` which file in it becomes which target."""
        target = Path(target)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=suffix, dir=target.parent))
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
        self._moves.clear()
