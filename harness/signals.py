"""Signal files (``harness/README.md``, run directories): read and validate CSV/Parquet tables,
write them atomically."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pandas as pd

from harness.errors import SignalFileError
from harness.publish import atomic_target

SUFFIXES = (".csv", ".parquet")


def column_name(variable: str) -> str:
    """The signal column of an FMU variable: ``tau[2]`` → ``tau2``, ``u[3]`` → ``u3``."""
    return variable.replace("[", "").replace("]", "")


def seat_input_columns(n: int) -> list[str]:
    """The seat unit's inputs as signal columns: ``q1 … qn``, ``F_x``, ``F_y``, ``omega_seat``."""
    return [*joint_columns("q", n), "F_x", "F_y", "omega_seat"]


def joint_columns(prefix: str, n: int) -> list[str]:
    """``prefix1 … prefixn`` (the signal files' naming, e.g. ``q1``, ``tau_ex3``)."""
    return [f"{prefix}{k}" for k in range(1, n + 1)]


def table_format(path: Path) -> str:
    """The table format of ``path`` by its suffix (``.csv`` or ``.parquet``), or a
    :class:`SignalFileError`."""
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise SignalFileError(
            f"{path}: unknown table format '{suffix}' (expected one of {', '.join(SUFFIXES)})"
        )
    return suffix


def read_signals(path: str | Path) -> pd.DataFrame:
    """Read a signal table (CSV or Parquet, chosen by the file's suffix)."""
    path = Path(path)
    if path.is_dir():
        raise SignalFileError(f"{path}: is a folder, not a signal file (expected a"
                              f" {' or '.join(SUFFIXES)} file)")
    suffix = table_format(path)
    if not path.exists():
        raise SignalFileError(f"{path}: no such signal file")
    try:
        return pd.read_csv(path) if suffix == ".csv" else pd.read_parquet(path)
    except (ValueError, OSError) as exc:
        raise SignalFileError(f"{path}: cannot read as {suffix[1:]}: {exc}") from exc


def write_table(frame: pd.DataFrame, path: str | Path) -> Path:
    """Write ``frame`` to CSV or Parquet atomically (temp file in the same folder, then rename)."""
    path = Path(path)
    suffix = table_format(path)
    fd, tmp = atomic_target(path)
    os.close(fd)
    try:
        if suffix == ".csv":
            frame.to_csv(tmp, index=False)
        else:
            frame.to_parquet(tmp, index=False)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def require_columns(frame: pd.DataFrame, columns: list[str], source: str) -> None:
    """Raise naming the first missing column and what the file has."""
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        have = ", ".join(map(str, frame.columns[:12]))
        raise SignalFileError(
            f"{source}: missing column '{missing[0]}'"
            + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else "")
            + f"; the file has: {have}"
        )


#: The joint-state columns of a signal file, ``q{k}``, ``dq{k}``, ``ddq{k}``.
JOINT_PREFIXES = ("q", "dq", "ddq")


def refuse_extra_joints(frame: pd.DataFrame, n: int, source: str) -> None:
    """Raise naming the joint-state columns of joints beyond ``n`` (``q4`` for a 3-link
    machine): a record of another machine, which read with this one would drop them."""
    pattern = re.compile(rf"^(?:{'|'.join(JOINT_PREFIXES)})(\d+)$")
    extra = [str(c) for c in frame.columns
             if (match := pattern.match(str(c))) and int(match[1]) > n]
    if extra:
        raise SignalFileError(
            f"{source}: column{'s' if len(extra) > 1 else ''} {', '.join(extra)} of joints"
            f" beyond the machine's {n} links (expected q1 … q{n}): a record of another"
            " machine? Give its machine file with --machine"
        )


def _where(frame: pd.DataFrame, row: int, column: str) -> str:
    """A row as a person finds it: its time when the table has usable times, else its line."""
    if column != "t" and "t" in frame.columns:
        t = pd.to_numeric(frame["t"], errors="coerce").to_numpy(dtype=float)
        if np.isfinite(t[row]):
            return f"at t = {t[row]:g} s"
    if row > 0 and column == "t":
        before = pd.to_numeric(frame["t"], errors="coerce").to_numpy(dtype=float)[row - 1]
        if np.isfinite(before):
            return f"after t = {before:g} s"
    return f"in data row {row + 1}"


def finite_values(frame: pd.DataFrame, columns: list[str], source: str) -> np.ndarray:
    """The columns as an (N, k) float array; a NaN, an infinity or text is an error naming where
    (the time of the first bad sample)."""
    out = np.empty((len(frame), len(columns)))
    for j, column in enumerate(columns):
        try:
            values = pd.to_numeric(frame[column], errors="raise").to_numpy(dtype=float)
        except (ValueError, TypeError) as exc:
            raise SignalFileError(f"{source}: column '{column}': expected numbers ({exc})") from exc
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise SignalFileError(
                f"{source}: column '{column}': expected finite numbers, found"
                f" {values[bad[0]]} {_where(frame, int(bad[0]), column)} ({bad.size} such"
                " samples)"
            )
        out[:, j] = values
    return out


def sampling_rate(frame: pd.DataFrame, source: str) -> float:
    """The sampling rate (Hz) of a signal table: one over the median step of its ``t``."""
    require_columns(frame, ["t"], source)
    t = finite_values(frame, ["t"], source)[:, 0]
    if t.size < 2 or not np.median(np.diff(t)) > 0:
        raise SignalFileError(f"{source}: column 't': expected at least 2 increasing times")
    return float(1.0 / np.median(np.diff(t)))


def uniform_period(t: np.ndarray, source: str, rtol: float = 1e-6) -> float:
    """The sampling period of a uniformly sampled time column; otherwise an error."""
    if t.size < 2:
        raise SignalFileError(f"{source}: column 't': expected at least 2 samples, got {t.size}")
    steps = np.diff(t)
    h = float(np.median(steps))
    if h <= 0.0:
        raise SignalFileError(f"{source}: column 't': expected increasing times")
    worst = int(np.argmax(np.abs(steps - h)))
    if abs(steps[worst] - h) > rtol * h:
        raise SignalFileError(
            f"{source}: column 't': expected uniform sampling (period {h:g} s), but the step"
            f" after t = {t[worst]:g} s is {steps[worst]:g} s"
        )
    return h
