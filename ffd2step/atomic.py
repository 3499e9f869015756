"""Files that appear whole or not at all: write beside the target, then rename."""

from __future__ import annotations

import os
import tempfile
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


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    with temporary_beside(path, ".tmp") as tmp:
        tmp.write_text(text)
        match_umask(tmp)
        os.replace(tmp, path)
