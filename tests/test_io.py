"""Tests of mrta.io: capped reading, output checks before work, atomic files and folders."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path
from typing import IO, Any

import pytest

import mrta.io as mio
from mrta.errors import InputError, OutputError
from mrta.io import (
    MARKER,
    atomic_file,
    atomic_folder,
    check_output_file,
    check_output_folder,
    read_json,
    read_text,
    write_json,
)


def test_read_text_refuses_a_file_over_the_cap(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A file larger than MRTA_MAX_FILE_MB is refused by its size, naming the variable."""
    monkeypatch.setenv("MRTA_MAX_FILE_MB", "0.001")
    big = tmp_path / "big.json"
    big.write_text(" " * 2000)
    with pytest.raises(InputError, match=r"larger than 1 kB.*MRTA_MAX_FILE_MB"):
        read_text(big, "instance")


def test_read_text_stops_reading_an_endless_device(monkeypatch: pytest.MonkeyPatch) -> None:
    """/dev/zero is read only up to the cap, then refused (no reading until memory runs out)."""
    monkeypatch.setenv("MRTA_MAX_FILE_MB", "0.01")
    with pytest.raises(InputError, match="'/dev/zero' is larger than"):
        read_text("/dev/zero", "instance")


def test_read_text_of_a_folder(tmp_path: Path) -> None:
    """A folder given as an input file is named as a folder."""
    with pytest.raises(InputError, match="is a folder"):
        read_text(tmp_path, "plan")


def test_bad_limit_variable_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A limit variable set to nonsense is an InputError naming it."""
    monkeypatch.setenv("MRTA_MAX_FILE_MB", "lots")
    (tmp_path / "a.json").write_text("{}")
    with pytest.raises(InputError, match="MRTA_MAX_FILE_MB='lots'"):
        read_text(tmp_path / "a.json", "instance")


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[" * 40 + "]" * 40, "nested more than 32 levels"),
        ("[" * 100_000 + "]" * 100_000, "nested"),
        ('{"a": [1, ' + "9" * 400 + "]}", "a[1]"),
        ('{"a": 1, "a": 2}', "appears twice"),
        ("[" + "1" * 5000 + "]", "not valid JSON"),
    ],
)
def test_read_json_rejects_hostile_content(tmp_path: Path, text: str, words: str) -> None:
    """Deep nesting, huge integers, duplicate keys: one InputError naming the file."""
    path = tmp_path / "x.json"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_json(path, "plan")
    assert words in str(info.value) and "x.json" in str(info.value)


def test_check_output_file_cases(tmp_path: Path) -> None:
    """Missing folder, a folder, a device: refused before any work, naming the path."""
    with pytest.raises(OutputError, match="does not exist"):
        check_output_file(tmp_path / "nope" / "p.json", "--out")
    with pytest.raises(OutputError, match="is a folder"):
        check_output_file(tmp_path, "--out")
    with pytest.raises(OutputError, match="not a regular file"):
        check_output_file("/dev/full", "--out")
    assert check_output_file(tmp_path / "p.json", "--out") == tmp_path / "p.json"
    assert not list(tmp_path.iterdir())  # the writability probe leaves nothing behind


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into read-only folders")
def test_check_output_file_read_only_folder(tmp_path: Path) -> None:
    """A folder without write permission is refused before any work."""
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(OutputError, match="cannot write in folder"):
            check_output_file(ro / "p.json", "--out")
    finally:
        ro.chmod(0o755)


def _full_disk_after(limit: int) -> Any:
    """A stand-in for mio._write that writes ``limit`` characters, then fails like a full disk."""

    def write(fh: IO[Any], data: str | bytes) -> None:
        fh.write(data[:limit])
        raise OSError(errno.ENOSPC, "No space left on device")

    return write


def test_full_disk_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A write that fails half-way leaves the old content and no temporary file."""
    path = tmp_path / "plan.json"
    write_json(path, {"good": True}, "plan")
    monkeypatch.setattr(mio, "_write", _full_disk_after(5))
    with pytest.raises(OutputError) as info:
        write_json(path, {"new": list(range(1000))}, "plan")
    assert "No space left on device" in str(info.value) and str(path) in str(info.value)
    assert json.loads(path.read_text()) == {"good": True}
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]


def test_atomic_file_keeps_old_content_on_any_exception(tmp_path: Path) -> None:
    """An exception inside the block (not only OSError) leaves the target untouched."""
    path = tmp_path / "a.txt"
    path.write_text("old")
    with pytest.raises(KeyboardInterrupt), atomic_file(path, "file") as fh:
        fh.write("new")
        raise KeyboardInterrupt
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_write_json_refuses_non_finite_values(tmp_path: Path) -> None:
    """Infinity would not be valid JSON: refused, and nothing is written."""
    with pytest.raises(OutputError, match="not finite"):
        write_json(tmp_path / "p.json", {"x": float("inf")}, "plan")
    assert not (tmp_path / "p.json").exists()


def test_atomic_folder_replaces_an_mrta_folder_whole(tmp_path: Path) -> None:
    """A folder mrta wrote is replaced as a whole: none of its old files stay."""
    out = tmp_path / "mission"
    with atomic_folder(out, "mission") as tmp:
        (tmp / "old_robot.yaml").write_text("x")
    assert (out / MARKER).is_file()
    with atomic_folder(out, "mission") as tmp:
        (tmp / "r0.yaml").write_text("y")
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "r0.yaml"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission"]


def test_atomic_folder_failure_keeps_the_old_folder(tmp_path: Path) -> None:
    """A failure half-way leaves the old folder as it was and no partial output."""
    out = tmp_path / "mission"
    with atomic_folder(out, "mission") as tmp:
        (tmp / "r0.yaml").write_text("old")
    with pytest.raises(OutputError, match="No space left"), atomic_folder(out, "mission") as tmp:
        (tmp / "r0.yaml").write_text("new")
        raise OSError(errno.ENOSPC, "No space left on device")
    assert (out / "r0.yaml").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission"]


def test_folder_with_foreign_files_needs_force(tmp_path: Path) -> None:
    """Files mrta did not write are never removed without force, and are named."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep")
    with pytest.raises(OutputError, match=r"notes\.txt.*--force"):
        check_output_folder(out, "--out")
    with atomic_folder(out, "mission", force=True) as tmp:
        (tmp / "r0.yaml").write_text("y")
    assert not (out / "notes.txt").exists()
    with pytest.raises(OutputError, match="is not a folder"):
        check_output_folder(out / "r0.yaml", "--out")
