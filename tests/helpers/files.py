"""What a folder holds, to assert that a refused command left it byte for byte as it was."""

from __future__ import annotations

import os
from pathlib import Path


def tree(root: Path) -> dict[str, object]:
    """Every entry under ``root``: links by target, files by content, folders by name."""
    out: dict[str, object] = {}
    for path in sorted(root.rglob("*")):
        key = str(path.relative_to(root))
        if path.is_symlink():
            out[key] = ("link", os.readlink(path))
        elif path.is_file():
            out[key] = path.read_bytes()
        else:
            out[key] = "folder"
    return out


def assert_refused_in_one_line(root: Path, capsys, arguments: list[str], expected: str) -> None:
    """``salient-seat ARGUMENTS`` exits 2 with one line on stderr that starts with the
    command's error prefix and ``expected``, and leaves ``root`` byte for byte as it was
    (``capsys``: pytest's capture fixture)."""
    from harness.cli import main

    before = tree(root)
    assert main(arguments) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"salient-seat {arguments[0]}: error: {expected}"), err
    assert len(err.splitlines()) == 1, err
    assert tree(root) == before
