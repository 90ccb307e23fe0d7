"""Files written whole or not at all, with ordinary permissions.

Every output footplace writes goes through here: the content is written to a temporary file next
to the target (created with mode ``0o666`` less the process umask, so 0644 under the usual umask
022, where ``tempfile.mkstemp`` would leave 0600) and renamed over the target, so a reader never
sees half a file and an interrupted write leaves the old file (or none).
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

FILE_MODE = 0o666  # before the umask, as open() creates files


def _temporary(path: Path) -> Path:
    """A fresh name next to ``path`` that keeps its suffix (writers infer formats from it)."""
    return path.with_name(f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}")


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path to write instead of ``path``; renamed over ``path`` when the block exits
    normally, removed when it raises. For writers that take a file name (numpy, matplotlib).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temporary(target)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (module docstring); returns the path."""
    target = Path(path)
    with atomic_path(target) as tmp:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, FILE_MODE)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
    return target


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    return write_bytes(path, text.encode("utf-8"))


def copy_file(source: str | os.PathLike[str], target: str | os.PathLike[str]) -> Path:
    """Copy ``source`` to ``target`` atomically; returns the target."""
    return write_bytes(target, Path(source).read_bytes())
