"""Temporary folders that a killed run cannot leak for good.

A folder is named ``<prefix><pid>_<random>`` after the process that made it.
:func:`make_temp` first removes every folder of that prefix whose process no
longer runs (left by a run killed with SIGKILL), so stale folders live only
until the next start. Folders of live processes are never touched.
:func:`remove_folder` removes a folder wholly even when Ctrl-C comes in the
middle (the interrupt is raised once the folder is gone).
Standard library only.
"""

from __future__ import annotations

import os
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


def make_temp(prefix: str, parent: Path | None = None) -> Path:
    """A new folder ``<parent>/<prefix><pid>_<random>`` (stale ones removed first)."""
    remove_stale(prefix, parent)
    return Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}_", dir=parent))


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
            break
        except KeyboardInterrupt as stop:       # finish first, then stop
            interrupt = interrupt or stop
    if interrupt is not None:
        raise interrupt
