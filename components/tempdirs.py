"""Temporary folders that a killed run cannot leak for good.

A folder is named ``<prefix><pid>_<random>`` after the process that made it.
:func:`make_temp` first removes every folder of that prefix whose process no
longer runs (left by a run killed with SIGKILL), so stale folders live only
until the next start. Folders of live processes are never touched.
:func:`remove_folder` removes a folder wholly even when Ctrl-C comes in the
middle (the interrupt is raised once the folder is gone).

A folder that this process made and that is still at its place when the
process exits (a Ctrl-C came between its creation and whatever removes or
publishes it) is removed at exit: :func:`make_temp` names each folder
before it creates it and keeps the name in :data:`MADE_HERE`, the one piece
of process state here. Standard library only.
"""

from __future__ import annotations

import atexit
import os
import secrets
import shutil
import tempfile
from pathlib import Path

__all__ = ["make_temp", "remove_folder", "remove_stale"]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(prefix: str, parent: Path | None = None) -> list[Path]:
    """Remove ``<parent>/<prefix><pid>_*`` folders of dead processes; return them."""
    parent = Path(parent or tempfile.gettempdir())
    removed = []
    try:
        names = os.listdir(parent)
    except OSError:
        return removed
    for name in names:
        if not name.startswith(prefix):
            continue
        pid_text = name[len(prefix):].split("_", 1)[0]
        if pid_text.isdigit() and int(pid_text) != os.getpid() and not _alive(int(pid_text)):
            path = parent / name
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


#: (pid, folder) of every folder :func:`make_temp` made and nothing removed yet
MADE_HERE: set[tuple[int, Path]] = set()


def make_temp(prefix: str, parent: Path | None = None) -> Path:
    """A new folder ``<parent>/<prefix><pid>_<random>``, mode 0700 (stale ones removed first).

    The name is kept before the folder exists, so an interrupt at any moment
    leaves no folder once the process exits.

    Raises
    ------
    FileExistsError
        If 100 random names were all taken.
    """
    remove_stale(prefix, parent)
    parent = Path(parent or tempfile.gettempdir())
    for _ in range(100):
        path = parent / f"{prefix}{os.getpid()}_{secrets.token_hex(6)}"
        MADE_HERE.add((os.getpid(), path))
        try:
            path.mkdir(mode=0o700)
        except FileExistsError:
            MADE_HERE.discard((os.getpid(), path))
            continue
        return path
    raise FileExistsError(f"no free temporary folder name {prefix}{os.getpid()}_* in {parent}")


@atexit.register
def _remove_left_behind() -> None:
    """At exit: remove the folders this process made that are still in their place."""
    for pid, path in list(MADE_HERE):
        if pid == os.getpid():         # a forked child never removes its parent's folders
            remove_folder(path)


def remove_folder(path: Path | str) -> None:
    """Remove the folder ``path`` (if it exists) wholly, then raise any interrupt that came.

    A ``KeyboardInterrupt`` during the removal would leave the rest of the
    folder behind; it is held until the removal is complete, then raised.

    Raises
    ------
    KeyboardInterrupt
        The first interrupt that came during the removal.
    """
    interrupt = None
    while True:
        try:
            shutil.rmtree(path, ignore_errors=True)
            MADE_HERE.discard((os.getpid(), Path(path)))
            break
        except KeyboardInterrupt as stop:       # finish first, then stop
            interrupt = interrupt or stop
    if interrupt is not None:
        raise interrupt
