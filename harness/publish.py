"""Writing results: destinations checked up front, atomic files and folders, PNG bytes of
figures, Markdown and HTML tables.

Every command checks its destinations before any work (:func:`check_folder_destination`,
:func:`check_file_destination`, :func:`check_owned_folder`), so a destination that cannot be
written is one :class:`~harness.errors.DestinationError` naming the option, the path and what
was expected. Every result file goes through :func:`write_atomic` (a temporary file in the same
folder, then a rename), so a reader never sees half a file and a failure leaves the previous
one in place; a result that is a whole folder goes through :func:`publish_folder` the same way.
"""

from __future__ import annotations

import contextlib
import html
import io
import json
import math
import os
import shutil
import signal
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from harness.errors import DestinationError

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def current_umask() -> int:
    """The process's umask (read by setting it and setting it back)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_target(path: Path) -> tuple[int, str]:
    """A temporary file beside ``path`` with the permissions a plain ``open`` would give."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.chmod(tmp, 0o666 & ~current_umask())
    return fd, tmp


def write_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    fd, tmp = atomic_target(path)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _nearest_existing(path: Path) -> Path:
    """``path`` itself when it exists (a dangling link counts), else its nearest ancestor that
    does."""
    path = path.absolute()
    return next(p for p in (path, *path.parents) if p.exists() or p.is_symlink())


def _cannot_create_in(folder: Path) -> str | None:
    """Why nothing can be created in the existing folder ``folder``, or None when it can.

    The permission bits first, then a real try (an empty folder made and removed at once),
    which also finds what the bits do not show: a read-only mount, ``/proc``, a user (root)
    the bits do not apply to."""
    if not os.access(folder, os.W_OK | os.X_OK):
        return "no permission to write there"
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".salient-seat-probe-", dir=folder))
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    return None


def check_creatable(path: Path, option: str, in_parent: bool = False) -> None:
    """Raise a :class:`DestinationError` unless ``path`` (when it exists) or its nearest
    existing ancestor is a folder one can create files in; ``in_parent``: start from ``path``'s
    folder (``path`` is made or replaced by a rename there)."""
    ancestor = _nearest_existing(path.parent if in_parent else path)
    if not ancestor.is_dir():
        raise DestinationError(f"{option} {path}: {ancestor} is a file, not a folder, so"
                               f" nothing can be written under it; expected a path in a folder")
    why = _cannot_create_in(ancestor)
    if why:
        raise DestinationError(f"{option} {path}: cannot write in {ancestor} ({why}); expected"
                               " a path in a folder you can write")


def check_folder_destination(path: str | Path, option: str) -> Path:
    """``path`` as a folder a command writes into: an existing folder it can write, or a new
    one whose nearest existing ancestor is a folder it can write."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise DestinationError(f"{option} {path}: is a file; expected a folder (an existing"
                               " one or a new name)")
    check_creatable(path, option)
    return path


def check_file_destination(path: str | Path, option: str) -> Path:
    """``path`` as a file a command writes (atomically, so an existing file is replaced): not a
    folder, in a folder that exists or can be made and can be written."""
    path = Path(path)
    if path.is_dir():
        raise DestinationError(f"{option} {path}: is a folder; expected a file name")
    check_creatable(path, option, in_parent=True)
    return path


def same_file(first: str | Path, second: str | Path) -> bool:
    """True when both paths name one existing file (also through a link or a hard link)."""
    try:
        return os.path.samefile(first, second)
    except OSError:
        return False


#: The file that marks a folder a command wrote as a whole (and so may replace).
MARKER = ".salient-seat"


def marker_kind(folder: Path) -> str | None:
    """What wrote ``folder`` (the ``kind`` :func:`mark_folder` gave), or None."""
    try:
        mark = json.loads((folder / MARKER).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    return mark.get("kind") if isinstance(mark, dict) else None


def mark_folder(folder: Path, kind: str) -> None:
    """Mark ``folder`` as written by the command ``kind`` (:func:`check_owned_folder`)."""
    write_atomic(folder / MARKER, (json.dumps({"kind": kind, "written_by":
                                               f"salient-seat {kind}"}) + "\n").encode())


def _a(kind: str) -> str:
    """``kind`` with its indefinite article: "a report", "an accept"."""
    return f"{'an' if kind[:1] in 'aeiou' else 'a'} {kind}"


def _refuse(path: Path, option: str, why: str) -> DestinationError:
    return DestinationError(f"{option} {path}: {why}; refusing to replace it (nothing was"
                            f" changed; choose another {option})")


def check_owned_folder(path: str | Path, option: str, kind: str, entries: frozenset[str],
                       written_before: Callable[[Path], bool] | None = None) -> Path:
    """``path`` as a folder the command ``kind`` writes as a whole: a new or empty folder, or
    one it wrote itself (marked by :func:`mark_folder`, or, for what it wrote before it marked
    its folders, one ``written_before`` recognises) holding nothing but ``entries``. It never
    replaces a file, a link or a folder of anything else; this check leaves nothing behind."""
    path = Path(path)
    if path.name in ("", ".", ".."):
        raise DestinationError(f"{option} {path}: expected a folder of its own; give a new"
                               f" folder name, e.g. {path / kind}")
    if path.is_symlink():
        raise _refuse(path, option, f"is a symbolic link (to {os.readlink(path)})")
    if path.exists() and not path.is_dir():
        raise _refuse(path, option, f"is a file, not {_a(kind)} folder")
    if path.is_dir() and any(path.iterdir()):
        if marker_kind(path) != kind and not (written_before and written_before(path)):
            raise _refuse(path, option, f"folder exists and is not {_a(kind)} folder"
                          f" (no {MARKER} written by salient-seat {kind})")
        foreign = sorted(p.name for p in path.iterdir() if p.name not in entries | {MARKER})
        if foreign:
            raise _refuse(path, option, f"{kind} folder also holds {', '.join(foreign[:3])},"
                          f" which salient-seat {kind} did not write")
    check_creatable(path, option, in_parent=True)
    return path


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back (delivered when the block ends), where the OS can."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _swap_in(new: Path, out: Path) -> None:
    """Put the folder ``new`` at ``out``, replacing an earlier ``out``: two renames, with
    Ctrl-C and SIGTERM held back between them, and the earlier folder put back on an error."""
    with _signals_held():
        if not out.exists():
            new.rename(out)
            return
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
        out.rename(old)
        try:
            new.rename(out)
        except BaseException:
            old.rename(out)
            raise
        shutil.rmtree(old, ignore_errors=True)


def publish_folder(out: Path, fill: Callable[[Path], None]) -> Path:
    """Write the folder ``out`` as a whole: ``fill`` writes into a temporary sibling, which then
    takes ``out``'s place, so an interruption leaves the earlier ``out`` or none, never part of
    one. The folder gets the permissions the user's umask gives."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        os.chmod(tmp, 0o777 & ~current_umask())
        fill(tmp)
        _swap_in(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def png_bytes(figure: Figure, dpi: int = 110) -> bytes:
    """A matplotlib figure rendered to PNG (Agg, no display needed)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(figure)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def format_value(value: float) -> str:
    """A number for a table: integers as such, others to four significant digits."""
    if not math.isfinite(value):
        return "n/a"
    if value == int(value) and abs(value) < 1e6:
        return f"{int(value)}"
    return f"{value:.4g}"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def html_table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
