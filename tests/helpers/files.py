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
