"""Temporary folders: stale ones of dead processes go, an interrupted removal still finishes."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from components import tempdirs
from components.tempdirs import make_temp, remove_folder, remove_stale


def _dead_pid() -> int:
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid


def test_make_temp_removes_folders_of_dead_processes_only(tmp_path):
    dead = tmp_path / f"run_{_dead_pid()}_abc"
    mine = tmp_path / f"run_{os.getpid()}_def"
    other_prefix = tmp_path / f"other_{_dead_pid()}_ghi"
    for folder in (dead, mine, other_prefix):
        (folder / "sub").mkdir(parents=True)
    made = make_temp("run_", tmp_path)
    assert made.name.startswith(f"run_{os.getpid()}_") and made.is_dir()
    assert not dead.exists() and mine.exists() and other_prefix.exists()
    assert remove_stale("other_", tmp_path) == [other_prefix] and not other_prefix.exists()


@pytest.mark.parametrize("interrupts", [1, 3])
def test_an_interrupt_during_the_removal_is_raised_after_the_folder_is_gone(tmp_path, monkeypatch,
                                                                            interrupts):
    folder = tmp_path / "extracted"
    for k in range(5):
        (folder / f"fmu{k}" / "binaries").mkdir(parents=True)
        (folder / f"fmu{k}" / "binaries" / "model.so").write_bytes(b"x" * 100)
    real_rmtree, calls = shutil.rmtree, []

    def interrupted_rmtree(path, ignore_errors=False):
        calls.append(path)
        if len(calls) <= interrupts:     # part of the folder removed, then Ctrl-C
            real_rmtree(next(p for p in sorted(folder.iterdir())), ignore_errors=True)
            raise KeyboardInterrupt(f"signal 2 #{len(calls)}")
        real_rmtree(path, ignore_errors=ignore_errors)

    monkeypatch.setattr(tempdirs.shutil, "rmtree", interrupted_rmtree)
    with pytest.raises(KeyboardInterrupt, match="signal 2 #1"):
        remove_folder(folder)
    assert not folder.exists() and len(calls) == interrupts + 1


def test_removing_a_missing_folder_does_nothing(tmp_path):
    remove_folder(tmp_path / "never made")
    assert list(tmp_path.iterdir()) == []


CHILD = """
import os, sys
from pathlib import Path
from components.tempdirs import make_temp
folder = make_temp("left_", Path(sys.argv[1]))
(folder / "file").write_text("x")
pid = os.fork()
if pid == 0:
    sys.exit(0)          # the forked child exits through atexit: the parent's folder stays
os.waitpid(pid, 0)
print("after the fork:", folder.exists(), flush=True)
raise KeyboardInterrupt  # nothing removes it: the exit does
"""


def test_a_folder_an_interrupt_left_behind_is_removed_at_exit_not_by_a_forked_child(tmp_path):
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, "-c", CHILD, str(tmp_path)], capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(root)}, timeout=60)
    assert "KeyboardInterrupt" in done.stderr
    assert "after the fork: True" in done.stdout, done.stdout + done.stderr
    assert list(tmp_path.iterdir()) == []
