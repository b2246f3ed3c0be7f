"""Destinations checked before any work and folders published whole: a file where a folder is
expected (and the reverse), a path under a file, a folder nothing can be written in, and a
folder of someone else's are each one DestinationError naming the option and the path; an
interrupted folder leaves the earlier one as it was."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from harness.errors import DestinationError
from harness.publish import (
    MARKER,
    check_file_destination,
    check_folder_destination,
    check_owned_folder,
    mark_folder,
    publish_folder,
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


ENTRIES = frozenset({"a.txt", "figures"})


def test_an_owned_folder_is_replaced_only_when_the_command_wrote_it(place):
    mine = place / "mine"
    mine.mkdir()
    (mine / "a.txt").write_text("the user's")
    before = tree(place)
    with pytest.raises(DestinationError, match=r"is not a report folder.*refusing to replace"):
        check_owned_folder(mine, "--out", "report", ENTRIES)
    mark_folder(mine, "main")
    with pytest.raises(DestinationError, match="is not a report folder"):
        check_owned_folder(mine, "--out", "report", ENTRIES)  # another command's folder
    (mine / MARKER).unlink()
    assert tree(place) == before
    written = publish_folder(place / "out", lambda f: mark_folder(f, "report"))
    assert check_owned_folder(written, "--out", "report", ENTRIES) == written
    (written / "notes.txt").write_text("mine")
    with pytest.raises(DestinationError, match=r"also holds notes\.txt"):
        check_owned_folder(written, "--out", "report", ENTRIES)
    with pytest.raises(DestinationError, match="is a file, not a report folder"):
        check_owned_folder(place / "afile", "--out", "report", ENTRIES)


def _fill(text: str, fail_after: int | None = None):
    def fill(folder: Path) -> None:
        mark_folder(folder, "report")
        for k in range(3):
            if k == fail_after:
                raise KeyboardInterrupt
            (folder / f"{k}.txt").write_text(text)
    return fill


def test_an_interrupted_folder_leaves_the_earlier_one_or_none(place):
    with pytest.raises(KeyboardInterrupt):
        publish_folder(place / "out", _fill("new", fail_after=2))
    assert sorted(p.name for p in place.iterdir()) == ["adir", "afile"]
    publish_folder(place / "out", _fill("old"))
    before = tree(place)
    with pytest.raises(KeyboardInterrupt):
        publish_folder(place / "out", _fill("new", fail_after=1))
    assert tree(place) == before
    publish_folder(place / "out", _fill("new"))
    assert (place / "out" / "2.txt").read_text() == "new"
    assert sorted(p.name for p in place.iterdir()) == ["adir", "afile", "out"]
