"""Result files written atomically: complete or absent, never torn.

Every file goes to a temporary name in its own folder (``.<name>.<random>.tmp``),
is flushed to disk and then renamed over its final name, so a run killed at
any moment leaves the previous file or the new one, never part of one. The
temporary name is chosen before the file is created, so Ctrl-C at any
moment leaves no temporary file either. A new file gets the mode any new file
gets (``0o666`` less the umask, usually ``rw-r--r--``), as ``open`` would give
it; a file written over keeps its mode. :func:`atomic_zip` writes a ZIP archive
that way. Standard library only.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
import zipfile
from pathlib import Path

__all__ = ["atomic_path", "atomic_zip", "write_text", "write_bytes"]


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; rename it to ``path`` on success.

    The caller writes the temporary file completely (any way it likes, e.g.
    ``fig.savefig(tmp)``); if the block raises, the temporary file is removed
    and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{secrets.token_hex(6)}.tmp"
    try:
        kept = stat.S_IMODE(os.stat(path).st_mode)     # written over: keep its mode
    except OSError:                                    # new (or unreadable): umask's mode
        kept = None
    try:
        # a new file as open() makes it; over a file, private until it has that file's mode
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL,
                         0o666 if kept is None else 0o600))
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        if kept is not None:
            os.chmod(tmp, kept)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_zip(path, compression: int = zipfile.ZIP_DEFLATED):
    """Yield a :class:`zipfile.ZipFile` open for writing ``path`` atomically.

    If the block raises, ``path`` is untouched and the block's exception
    propagates as it was: an interrupt inside ``zipfile`` can leave a member
    open for writing, and closing the archive then raises a ``ValueError``
    that would replace a ``KeyboardInterrupt``; the half-written archive is
    dropped instead.
    """
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        archive = zipfile.ZipFile(handle, "w", compression)
        try:
            yield archive
        except BaseException:
            try:
                archive.close()
            except ValueError:     # a member still open: drop the archive, keep the error
                archive.fp = None  # (the file itself is closed by the with)
            raise
        archive.close()


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and return the path."""
    return write_bytes(path, text.encode("utf-8"))
