"""Destinations checked before any work: a file where a folder is expected (and the reverse),
a path under a file and a folder nothing can be written in are each one DestinationError
naming the option and the path."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from harness.errors import DestinationError
from harness.publish import (
    check_file_destination,
    check_folder_destination,
    same_file,
)
from tests.helpers.files import tree

AS_ROOT = os.geteuid() == 0


@pytest.fixture
def place(tmp_path: Path) -> Path:
    """A folder with a file ``afile`` and a folder ``adir``."""
    (tmp_path / "afile").write_text("mine")
    (tmp_path / "adir").mkdir()
    return tmp_path


@pytest.mark.parametrize(("name", "expected"), [
    ("afile", "is a file; expected a folder"),
    ("afile/sub", "afile is a file, not a folder"),
    ("afile/sub/deeper", "afile is a file, not a folder"),
])
def test_a_folder_destination_must_be_a_folder_under_folders(place, name, expected):
    before = tree(place)
    with pytest.raises(DestinationError) as info:
        check_folder_destination(place / name, "--out")
    assert str(info.value).startswith(f"--out {place / name}: ") and expected in str(info.value)
    assert tree(place) == before


@pytest.mark.parametrize(("name", "expected"), [
    ("adir", "is a folder; expected a file name"),
    ("afile/x.json", "afile is a file, not a folder"),
])
def test_a_file_destination_must_be_a_file_in_a_folder(place, name, expected):
    before = tree(place)
    with pytest.raises(DestinationError) as info:
        check_file_destination(place / name, "--json")
    assert str(info.value).startswith(f"--json {place / name}: ") and expected in str(info.value)
    assert tree(place) == before


def test_new_and_existing_destinations_are_fine_and_nothing_is_made(place):
    before = tree(place)
    for name in ("adir", "new", "new/deeper"):
        assert check_folder_destination(place / name, "--out") == place / name
    for name in ("afile", "x.json", "new/x.json"):
        assert check_file_destination(place / name, "--junit") == place / name
    assert tree(place) == before


def test_a_folder_nothing_can_be_created_in_is_refused():
    with pytest.raises(DestinationError, match=r"--out /proc/x: cannot write in /proc"):
        check_folder_destination("/proc/x", "--out")
    with pytest.raises(DestinationError, match=r"--junit /proc/j\.xml: cannot write in /proc"):
        check_file_destination("/proc/j.xml", "--junit")


@pytest.mark.skipif(AS_ROOT, reason="root writes in read-only folders")
def test_a_read_only_folder_is_refused(place):
    locked = place / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        with pytest.raises(DestinationError, match="no permission to write there"):
            check_folder_destination(locked / "out", "--out")
        with pytest.raises(DestinationError, match="no permission to write there"):
            check_file_destination(locked / "j.xml", "--junit")
    finally:
        locked.chmod(0o755)


def test_same_file_sees_links_and_hard_links(place):
    (place / "link").symlink_to(place / "afile")
    os.link(place / "afile", place / "hard")
    assert same_file(place / "afile", place / "link")
    assert same_file(place / "hard", place / "afile")
    assert not same_file(place / "afile", place / "absent")
