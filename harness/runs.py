"""Runs: the one :class:`Run` type and the run-directory format (its only writer and reader).

A run directory holds

- ``signals.parquet``: one row per 5 ms sample, the signal columns of ``harness/README.md``
  (``t``, the seat unit's inputs and outputs, the plant's ``true_*`` truth and event flags);
- ``events.csv``: ``kind,t_start,t_end`` from the plant's own state (may be empty);
- ``run.json``: what made the run (scenario, design, parameters, machine file and its text,
  backend, …), every path absolute.

:func:`write_run` writes the whole directory beside its destination under a temporary name and
renames it into place, so a failed run never leaves a half-written result, and it replaces only
an earlier run directory (one a run wrote, holding nothing else), never anything else
(:func:`check_destination`, which commands call before they run). :func:`read_run` checks
everything it reads and names the file, the field and what was expected.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness.errors import RunDirectoryError
from harness.publish import check_creatable, publish_folder
from harness.signals import SignalFileError, finite_values, uniform_period
from models.machine import (
    MACHINES_DIR,
    Machine,
    load_machine,
    machine_from_dict,
)
from models.sampling import STEP_SIZE
from models.toml_checker import recorded_toml

SIGNALS = "signals.parquet"
EVENTS = "events.csv"
META = "run.json"
#: The field of ``run.json`` holding the machine file's text (:func:`machine_record`).
MACHINE_TEXT = "machine_toml"
EVENT_COLUMNS = ("kind", "t_start", "t_end")

#: The fewest samples a run needs to be scored.
MIN_SAMPLES = 64


def empty_events() -> pd.DataFrame:
    """An events table without rows."""
    return pd.DataFrame({"kind": pd.Series([], dtype=str), "t_start": pd.Series([], dtype=float),
                         "t_end": pd.Series([], dtype=float)})


@dataclass(frozen=True)
class Run:
    """One run: its signals, its events, what made it, the machine, and where it lives."""

    signals: pd.DataFrame
    events: pd.DataFrame
    machine: Machine
    meta: dict[str, Any] = field(default_factory=dict)
    directory: Path | None = None

    @property
    def t(self) -> np.ndarray:
        return self.signals["t"].to_numpy(dtype=float)

    @property
    def dt(self) -> float:
        t = self.t
        return float(t[1] - t[0]) if t.size > 1 else float(self.meta.get("dt", STEP_SIZE))

    @property
    def source(self) -> str:
        """What to name in messages about the run's signals."""
        return str(self.directory / SIGNALS) if self.directory else "<run>"

    def with_meta(self, **meta: Any) -> Run:
        """The same run with more metadata."""
        return replace(self, meta=self.meta | meta)


#: What a run directory may hold: what :func:`write_run` writes and the default report folder.
RUN_ENTRIES = frozenset({SIGNALS, EVENTS, META, "report"})


def is_run_directory(path: Path) -> bool:
    """True when ``path`` is a folder a run wrote: a real folder (not a link) with a
    ``run.json`` that :func:`write_run` wrote (a JSON object with ``machine`` and ``n``)."""
    if path.is_symlink() or not path.is_dir() or not (path / META).is_file():
        return False
    try:
        meta = json.loads((path / META).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(meta, dict) and {"machine", "n"} <= set(meta)


def _refuse(out: Path, why: str) -> RunDirectoryError:
    return RunDirectoryError(f"{out}: {why}; refusing to replace it (nothing was changed;"
                             " choose another --out)")


def check_destination(out_dir: str | Path, option: str = "--out") -> Path:
    """``out_dir`` as a run destination, or a :class:`RunDirectoryError` that says why not.

    A run may create a new folder or replace an earlier run directory that holds only what a
    run writes; it never replaces a file, a link, a folder of anything else, the current folder
    or one of its parents, and this check leaves nothing behind. A folder it cannot be written
    in is a :class:`~harness.errors.DestinationError` naming ``option``."""
    out = Path(out_dir)
    if out.name in ("", ".", "..") or out.resolve() == out.resolve().parent:
        raise RunDirectoryError(
            f"{out_dir}: a run needs a folder of its own; give a new folder name, e.g."
            f" {Path(out_dir) / 'my-run'}")
    if out.is_symlink():
        raise _refuse(out, f"is a symbolic link (to {os.readlink(out)}), not a run directory")
    if out.exists() and not out.is_dir():
        raise _refuse(out, "is a file, not a run directory")
    cwd = Path.cwd().resolve()
    if out.exists() and (out.resolve() == cwd or out.resolve() in cwd.parents):
        raise _refuse(out, "is the current folder or holds it")
    if out.is_dir() and any(out.iterdir()):
        if not is_run_directory(out):
            raise _refuse(out, f"folder exists and is not a run directory (no {META} written"
                          " by a run)")
        foreign = sorted(p.name for p in out.iterdir() if p.name not in RUN_ENTRIES)
        if foreign:
            raise _refuse(out, f"run directory also holds {', '.join(foreign[:3])}, which a"
                          " run did not write")
    check_creatable(out, option, in_parent=True)
    return out


def write_run(run: Run, out_dir: str | Path) -> Path:
    """Write ``run`` to ``out_dir`` (a new folder, or replacing an earlier run); return it.

    The folder is written whole beside its destination and renamed into place
    (:func:`harness.publish.publish_folder`), with the permissions the user's umask gives."""
    out_dir = check_destination(out_dir)

    def fill(tmp: Path) -> None:
        run.signals.to_parquet(tmp / SIGNALS, index=False)
        run.events.to_csv(tmp / EVENTS, index=False)
        meta = {"machine": run.machine.source, "n": run.machine.n} | run.meta
        meta |= machine_record(run.machine)
        (tmp / META).write_text(json.dumps(meta, indent=2, default=str) + "\n")

    return publish_folder(out_dir, fill)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirectoryError(f"{path}: not valid JSON: {exc}") from exc
    if not isinstance(meta, dict):
        raise RunDirectoryError(f"{path}: expected a JSON object, got {type(meta).__name__}")
    return meta


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_strings(value: Any) -> bool:
    return isinstance(value, list) and all(isinstance(v, str) for v in value)


#: The fields of ``run.json`` the reader uses: what each must be, and the test of it.
META_FIELDS: dict[str, tuple[str, Callable[[Any], bool]]] = {
    "dt": ("a positive number of seconds",
           lambda v: _is_number(v) and math.isfinite(v) and v > 0),
    "n": ("a whole number of links of at least 1",
          lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1),
    "machine": ("the machine file's path (a string)", lambda v: isinstance(v, str) and v != ""),
    "scenario": ("a string", lambda v: isinstance(v, str)),
    "scenario_file": ("a path (a string)", lambda v: isinstance(v, str)),
    "design": ("a string", lambda v: isinstance(v, str)),
    "log": ("a path (a string)", lambda v: isinstance(v, str)),
    "log_notes": ("a list of strings", _is_strings),
    "plant_notes": ("a list of strings", _is_strings),
}


def checked_meta(meta: dict[str, Any], source: Path) -> dict[str, Any]:
    """``meta`` (a ``run.json``) with every field of :data:`META_FIELDS` it has checked; a
    :class:`RunDirectoryError` naming ``source``, the field and what was expected otherwise."""
    for key, (expected, valid) in META_FIELDS.items():
        if key in meta and not valid(meta[key]):
            raise RunDirectoryError(f"{source}: field '{key}': expected {expected}, got"
                                    f" {meta[key]!r}")
    return meta


def machine_record(machine: Machine) -> dict[str, str]:
    """``machine_toml``: the machine file's text, so that a run directory carries the machine
    it ran on and is scored on that machine from any folder, whatever happens to the file
    since (nothing for a machine that has no file)."""
    path = Path(machine.source)
    return {MACHINE_TEXT: path.read_text(encoding="utf-8")} if path.is_file() else {}


def _machine(meta: dict[str, Any], directory: Path, source: Path) -> Machine:
    data = recorded_toml(meta, MACHINE_TEXT, str(source), RunDirectoryError, "machine")
    if data is not None:
        where = f"{source}: field '{MACHINE_TEXT}' (recorded from {meta.get('machine')})"
        machine = machine_from_dict(data, source=where)  # its errors name run.json's field
        return replace(machine, source=str(meta.get("machine") or where))
    value = meta.get("machine")
    if value is None:
        raise RunDirectoryError(f"{source}: missing field 'machine' (expected the path of the"
                                " machine file the run ran on)")
    path = Path(value)
    for candidate in (path, directory / path, MACHINES_DIR / path.name):
        if candidate.exists():
            return load_machine(candidate)
    raise RunDirectoryError(f"{source}: field 'machine': no machine file at {value!r}")


def read_events(path: Path) -> pd.DataFrame:
    """``events.csv`` as a table ``kind, t_start, t_end`` (no rows when the file is empty; a
    run without events writes its header alone)."""
    if path.stat().st_size == 0:
        return empty_events()
    try:
        frame = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        return empty_events()
    except (ValueError, OSError) as exc:
        raise RunDirectoryError(f"{path}: cannot read as CSV: {exc}") from exc
    for column in EVENT_COLUMNS:
        if column not in frame.columns:
            raise RunDirectoryError(
                f"{path}: missing column '{column}' (expected kind,t_start,t_end)")
    times = finite_values(frame, ["t_start", "t_end"], str(path))
    bad = np.flatnonzero(times[:, 1] < times[:, 0])
    if bad.size:
        raise RunDirectoryError(
            f"{path}: event at t_start = {times[bad[0], 0]:g} s: expected t_end >= t_start,"
            f" got t_end = {times[bad[0], 1]:g} s")
    return pd.DataFrame(
        {"kind": frame["kind"].astype(str), "t_start": times[:, 0], "t_end": times[:, 1]})


def read_run(directory: str | Path) -> Run:
    """Read and check a run directory (module docstring)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise RunDirectoryError(f"{directory}: not a run directory")
    missing = [name for name in (SIGNALS, EVENTS, META) if not (directory / name).is_file()]
    if missing:
        raise RunDirectoryError(f"{directory}: no {' and no '.join(missing)} in this folder (a"
                                f" run directory holds {SIGNALS}, {EVENTS} and {META}, as"
                                " salient-seat run writes it)")
    path = directory / SIGNALS
    try:
        signals = pd.read_parquet(path)
    except (ValueError, OSError) as exc:
        raise RunDirectoryError(f"{path}: cannot read as parquet: {exc}") from exc
    if "t" not in signals.columns:
        raise RunDirectoryError(f"{path}: missing column 't'")
    try:
        t = finite_values(signals, ["t"], str(path))[:, 0]
        dt = uniform_period(t, str(path))
    except SignalFileError as exc:
        raise RunDirectoryError(str(exc)) from exc
    meta_path = directory / META
    meta = checked_meta(_read_json(meta_path), meta_path)
    if "dt" in meta and not math.isclose(meta["dt"], dt, rel_tol=1e-6):
        raise RunDirectoryError(
            f"{meta_path}: field 'dt': {meta['dt']} s, but {path} is sampled every {dt:g} s")
    machine = _machine(meta, directory, meta_path)
    if "n" in meta and meta["n"] != machine.n:
        raise RunDirectoryError(
            f"{meta_path}: field 'n': {meta['n']}, but the machine has {machine.n} links")
    if len(t) < MIN_SAMPLES:
        raise RunDirectoryError(f"{path}: expected at least {MIN_SAMPLES} samples, got"
                                f" {len(t)}")
    return Run(signals, read_events(directory / EVENTS), machine, meta, directory)
