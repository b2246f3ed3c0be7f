"""Recorded logs in place of the plant (``harness/README.md``, log replay): validate, repair
what is safe, refuse what is not.

A log needs ``t``, ``q1…qn``, ``F_x``, ``F_y``, ``omega_seat``, and no joint columns beyond the
machine's n (a log of another machine is refused, not cut). What is done with it:

- **Time** must increase. A uniform 200 Hz log is used as it is. Jittered timestamps (every step
  within ±50 % of the median) and uniform logs at another rate are interpolated onto a 200 Hz grid
  when the original rate is at least ``MIN_RATE_HZ`` (its Nyquist band then covers the 0–10 Hz the
  scores use); faster logs are first low-passed below 100 Hz so nothing aliases.
- **Holes** (missing rows, as dropped packets leave: a step longer than 1.5 periods) of at most
  ``MAX_GAP_S`` between the samples on either side are bridged like NaN gaps, by linear
  interpolation on the log's own period; a longer hole is refused, naming its times.
- **NaN gaps** of at most ``MAX_GAP_S`` in a column are bridged by linear interpolation; a longer
  gap is refused, naming the column and the time span. Gaps at the very start or end are refused
  too (nothing to interpolate from).

Every refusal names the file, the column and the time (never a row); every repair is reported
in :attr:`LogRecord.notes` so a run's report can say what was done.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import signal

from harness.errors import SignalFileError
from harness.signals import (
    read_signals,
    refuse_extra_joints,
    require_columns,
    seat_input_columns,
)
from models.sampling import STEP_SIZE

MIN_RATE_HZ = 50.0
MAX_GAP_S = 0.1
JITTER = 0.5


@dataclass(frozen=True)
class LogRecord:
    """A log on the 200 Hz grid: ``t`` (N,), the seat unit's inputs ``u`` (N, n + 3)."""

    t: np.ndarray
    u: np.ndarray
    columns: tuple[str, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)


def _bridge_nan_gaps(t: np.ndarray, x: np.ndarray, column: str, source: str,
                     notes: list[str]) -> np.ndarray:
    bad = ~np.isfinite(x)
    if not bad.any():
        return x
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
    starts, stops = edges[::2], edges[1::2]
    for a, b in zip(starts, stops, strict=True):
        if a == 0 or b == x.size:
            raise SignalFileError(
                f"{source}: column '{column}': non-finite values at the "
                f"{'start' if a == 0 else 'end'} of the log (t = {t[a]:g} … {t[b - 1]:g} s);"
                " nothing to interpolate from"
            )
        span = t[b] - t[a - 1]
        if span > MAX_GAP_S + 1e-12:
            raise SignalFileError(
                f"{source}: column '{column}': gap of non-finite values from t = {t[a]:g} s to"
                f" {t[b - 1]:g} s ({span:.3g} s) is longer than {MAX_GAP_S} s; refusing to"
                " invent data"
            )
    good = ~bad
    repaired = x.copy()
    repaired[bad] = np.interp(t[bad], t[good], x[good])
    notes.append(f"column '{column}': bridged {len(starts)} non-finite gap(s) of at most"
                 f" {MAX_GAP_S} s by linear interpolation ({int(bad.sum())} samples)")
    return repaired


def _spans(starts: np.ndarray, ends: np.ndarray, limit: int = 5) -> str:
    """``t = a … b s, …`` for the first ``limit`` spans, and how many more there are."""
    shown = ", ".join(f"{a:g} … {b:g} s" for a, b in zip(starts[:limit], ends[:limit],
                                                          strict=True))
    more = f" and {starts.size - limit} more" if starts.size > limit else ""
    return f"t = {shown}{more}"


def _bridge_holes(t: np.ndarray, values: np.ndarray, source: str, notes: list[str]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Rows inserted where the timestamps skip samples (module docstring), by linear
    interpolation on the log's median period; a hole longer than ``MAX_GAP_S`` refused."""
    steps = np.diff(t)
    period = float(np.median(steps))
    holes = np.flatnonzero(steps > (1.0 + JITTER) * period)
    if holes.size == 0:
        return t, values
    long = holes[steps[holes] > MAX_GAP_S + 1e-12]
    if long.size:
        i = int(long[0])
        raise SignalFileError(
            f"{source}: column 't': no samples from t = {t[i]:g} s to {t[i + 1]:g} s"
            f" ({steps[i]:.3g} s, longer than the {MAX_GAP_S} s a hole may be bridged over);"
            " refusing to invent data")
    pieces_t, pieces_v, start, added = [], [], 0, 0
    for i in holes:
        missing = max(int(np.rint(steps[i] / period)) - 1, 1)
        fraction = np.arange(1, missing + 1) / (missing + 1)
        pieces_t += [t[start : i + 1], t[i] + fraction * steps[i]]
        pieces_v += [values[start : i + 1],
                     values[i] + fraction[:, None] * (values[i + 1] - values[i])]
        start, added = i + 1, added + missing
    pieces_t.append(t[start:])
    pieces_v.append(values[start:])
    notes.append(f"column 't': bridged {holes.size} hole(s) without rows of at most"
                 f" {MAX_GAP_S} s by linear interpolation ({added} samples) at"
                 f" {_spans(t[holes], t[holes + 1])}")
    return np.concatenate(pieces_t), np.vstack(pieces_v)


def _on_grid(t: np.ndarray, values: np.ndarray, source: str, notes: list[str]
             ) -> tuple[np.ndarray, np.ndarray]:
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise SignalFileError(f"{source}: column 't': times must increase, but t = {t[i]:g} s"
                              f" is followed by t = {t[i + 1]:g} s")
    t, values = _bridge_holes(t, values, source, notes)
    steps = np.diff(t)
    period = float(np.median(steps))
    deviation = np.abs(steps - period)
    uniform = np.max(deviation) <= 1e-6 * period
    if uniform and abs(period - STEP_SIZE) <= 1e-9:
        return t, values
    if not uniform and np.max(deviation) > JITTER * period:
        i = int(np.argmax(deviation))
        raise SignalFileError(
            f"{source}: column 't': sampling is neither uniform nor jittered about one period"
            f" (a step of {steps[i]:g} s after t = {t[i]:g} s, median {period:g} s)")
    rate = 1.0 / period
    if rate < MIN_RATE_HZ:
        raise SignalFileError(
            f"{source}: column 't': sampled at {rate:.3g} Hz; at least {MIN_RATE_HZ:g} Hz is"
            " needed to resample to 200 Hz safely"
        )
    if rate > 1.0 / STEP_SIZE * 1.01:
        sos = signal.butter(8, 0.8 * 0.5 / STEP_SIZE, fs=rate, output="sos")
        values = signal.sosfiltfilt(sos, values, axis=0)
        notes.append(f"low-passed at {0.4 / STEP_SIZE:g} Hz before resampling from"
                     f" {rate:.4g} Hz")
    grid = t[0] + np.arange(int(np.floor((t[-1] - t[0]) / STEP_SIZE + 1e-9)) + 1
                            ) * STEP_SIZE
    resampled = np.column_stack([np.interp(grid, t, values[:, j])
                                 for j in range(values.shape[1])])
    kind = "uniform" if uniform else "jittered"
    notes.append(f"resampled from {kind} {rate:.4g} Hz to 200 Hz by linear interpolation")
    return grid, resampled


def log_record(frame: pd.DataFrame, n: int, source: str = "<log>") -> LogRecord:
    """Validate and repair a recorded log (module docstring) into seat-unit inputs."""
    columns = seat_input_columns(n)
    require_columns(frame, ["t", *columns], source)
    refuse_extra_joints(frame, n, source)
    notes: list[str] = []
    try:
        t = pd.to_numeric(frame["t"], errors="raise").to_numpy(dtype=float)
    except (ValueError, TypeError) as exc:
        raise SignalFileError(f"{source}: column 't': expected numbers ({exc})") from exc
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        after = f"after t = {t[bad[0] - 1]:g} s" if bad[0] > 0 else "at the start of the log"
        raise SignalFileError(f"{source}: column 't': expected finite times, found"
                              f" {t[bad[0]]} {after}")
    if t.size < 16:
        raise SignalFileError(f"{source}: expected at least 16 samples, got {t.size}")
    values = np.empty((t.size, len(columns)))
    for j, column in enumerate(columns):
        try:
            raw = pd.to_numeric(frame[column], errors="raise").to_numpy(dtype=float)
        except (ValueError, TypeError) as exc:
            raise SignalFileError(f"{source}: column '{column}': expected numbers ({exc})") from exc
        values[:, j] = _bridge_nan_gaps(t, raw, column, source, notes)
    grid, values = _on_grid(t, values, source, notes)
    return LogRecord(grid, values, tuple(columns), tuple(notes))


def read_log(path: str | Path, n: int) -> LogRecord:
    """Read a CSV/Parquet log and validate it (:func:`log_record`)."""
    return log_record(read_signals(path), n, str(path))
