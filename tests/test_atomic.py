"""Atomic result files: complete or absent, and an interrupt stays an interrupt."""

from __future__ import annotations

import gc
import os
import stat
import sys
import zipfile

import pytest

from components.atomic import atomic_path, atomic_zip, write_text


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = write_text(tmp_path / "metrics.json", "old")
    with pytest.raises(RuntimeError, match="half way"):
        with atomic_path(target) as tmp:
            tmp.write_text("new, but not all of it")
            raise RuntimeError("half way")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_a_new_file_has_the_umask_s_mode_and_one_written_over_keeps_its_own(tmp_path, umask):
    old = os.umask(umask)
    try:
        written = write_text(tmp_path / "metrics.json", "{}")
        with atomic_zip(tmp_path / "loop.ssp") as archive:
            archive.writestr("a", "b")
    finally:
        os.umask(old)
    for path in (written, tmp_path / "loop.ssp"):
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
        path.chmod(0o640)                                   # a mode chosen for the file
    with atomic_path(written) as tmp:                       # private while it is written
        assert stat.S_IMODE(tmp.stat().st_mode) == 0o600
        tmp.write_text("{}")
    with atomic_zip(tmp_path / "loop.ssp") as archive:
        archive.writestr("a", "c")
    for path in (written, tmp_path / "loop.ssp"):
        assert stat.S_IMODE(path.stat().st_mode) == 0o640


def test_a_zip_is_renamed_into_place_only_when_complete(tmp_path):
    target = tmp_path / "loop.ssp"
    with atomic_zip(target) as archive:
        archive.writestr("SystemStructure.ssd", "<ssd/>")
        assert not target.exists()
    with zipfile.ZipFile(target) as archive:
        assert archive.testzip() is None and archive.read("SystemStructure.ssd") == b"<ssd/>"
    assert [p.name for p in tmp_path.iterdir()] == ["loop.ssp"]


@pytest.mark.parametrize("member_open", [True, False])
def test_an_interrupt_inside_a_zip_write_stays_an_interrupt(tmp_path, monkeypatch, member_open):
    """zipfile's "open writing handle" ValueError on close must not replace Ctrl-C."""
    unraisable = []
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    target = write_text(tmp_path / "loop.ssp", "the previous archive")
    with pytest.raises(KeyboardInterrupt, match="signal 2"):
        with atomic_zip(target) as archive:
            archive.writestr("a.txt", "a")
            if member_open:
                # the state an interrupt inside ZipFile.open leaves (after it marked the
                # archive as writing, before the member's handle existed); as measured in
                # a scenario run, where ZipFile.close then raised ValueError instead
                archive._writing = True
            raise KeyboardInterrupt("signal 2")
    del archive
    gc.collect()
    assert unraisable == []            # no "Exception ignored in ZipFile.__del__"
    assert target.read_text() == "the previous archive"
    assert [p.name for p in tmp_path.iterdir()] == ["loop.ssp"]
