"""The one reader and field checker of every TOML file a user writes (machine, scenario, designs
and acceptance files), so the same mistake gets the same words everywhere.

Every message has the form ``<file>: <place>: <what is wrong>``, e.g.
``m.toml: links[2] (boom): field 'm': expected a positive number, got -3.0``,
``s.toml: soil: unknown key 'cuting' (did you mean 'cutting'? allowed: …)`` or
``s.toml: top level: missing field 'duration' (expected a positive number)``. The checker raises
the error class it was given, a :class:`~models.errors.UserError` subclass per kind of file.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Any

from models.errors import UserError


def read_toml(path: str | Path, error: type[UserError], kind: str) -> dict[str, Any]:
    """The parsed TOML file ``path``; ``error`` (naming the file) when it cannot be read or is
    not TOML. ``kind`` names the file in messages ("machine", "scenario", …)."""
    path = Path(path)
    if path.is_dir():
        raise error(f"{path}: is a folder, not a {kind} file")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"{path}: cannot read {kind} file: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise error(f"{path}: cannot read {kind} file: not UTF-8 text ({exc.reason})") from exc
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from exc


def recorded_toml(meta: dict[str, Any], field: str, where: str, error: type[UserError],
                  kind: str) -> dict[str, Any] | None:
    """The parsed text of a file that ``meta[field]`` recorded (a run's ``run.json``), None
    when it recorded none; ``error`` naming ``where`` and the field when it is no text or not
    TOML. ``kind`` names the file in messages."""
    text = meta.get(field)
    if text is None:
        return None
    if not isinstance(text, str):
        raise error(f"{where}: field '{field}': expected the {kind} file's text, got {text!r}")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{where}: field '{field}': not a {kind} file: {exc}") from exc


def _is_number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float)


class FieldChecker:
    """Checks the fields of one parsed file; every error names the file, the place and what
    was expected (module docstring)."""

    def __init__(self, source: str, error: type[UserError] = UserError) -> None:
        self.source = source
        self.error_type = error

    def error(self, where: str, message: str) -> UserError:
        """An error at ``where`` (a table, a link, a timeline entry; "" for the top level)."""
        return self.error_type(f"{self.source}: {where or 'top level'}: {message}")

    def invalid(self, where: str, key: str, expected: str, got: Any) -> UserError:
        return self.error(where, f"field '{key}': expected {expected}, got {got!r}")

    def missing(self, where: str, key: str, expected: str) -> UserError:
        return self.error(where, f"missing field '{key}' (expected {expected})")

    def keys(self, table: Any, allowed: set[str] | frozenset[str], where: str) -> dict[str, Any]:
        """``table`` itself, after checking it is a table with only ``allowed`` keys."""
        if not isinstance(table, dict):
            raise self.error(where, f"expected a table, got {table!r}")
        unknown = sorted(set(table) - set(allowed))
        if unknown:
            raise self.error(where, unknown_key(unknown[0], allowed))
        return table

    def table(self, data: dict[str, Any], key: str, allowed: set[str] | frozenset[str],
              where: str | None = None) -> dict[str, Any]:
        """The optional sub-table ``key`` of ``data`` (empty when absent), keys checked."""
        if key not in data:
            return {}
        return self.keys(data[key], allowed, key if where is None else where)

    def number(self, table: dict[str, Any], key: str, where: str,
               default: float | None = None, *, positive: bool = False,
               non_negative: bool = False, minimum: float | None = None,
               maximum: float | None = None, why: str = "") -> float:
        """A finite number (``default`` when absent; required when ``default`` is None).

        ``minimum`` and ``maximum`` bound it; ``why`` says in the message why the bounds
        exist."""
        expected = ("a positive number" if positive else "a number ≥ 0" if non_negative
                    else "a finite number")
        if key not in table:
            if default is None:
                raise self.missing(where, key, expected)
            return default
        value = table[key]
        if not _is_number(value) or not math.isfinite(float(value)):
            raise self.invalid(where, key, "a finite number", value)
        if (positive and value <= 0) or (non_negative and value < 0):
            raise self.invalid(where, key, expected, value)
        reason = f": {why}" if why else ""
        if minimum is not None and value < minimum:
            raise self.error(where, f"field '{key}': expected at least {minimum:g}, got"
                             f" {value!r}{reason}")
        if maximum is not None and value > maximum:
            raise self.error(where, f"field '{key}': expected at most {maximum:g}, got"
                             f" {value!r}{reason}")
        return float(value)

    def integer(self, table: dict[str, Any], key: str, where: str, low: int, high: int,
                default: int | None = None) -> int:
        """An integer in ``[low, high]`` (``default`` when absent; required when None)."""
        expected = f"an integer from {low} to {high}"
        if key not in table:
            if default is None:
                raise self.missing(where, key, expected)
            return default
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise self.invalid(where, key, expected, value)
        return value

    def vector(self, table: dict[str, Any], key: str, where: str, length: int,
               default: tuple[float, ...] | None = None) -> tuple[float, ...]:
        """A list of ``length`` finite numbers (``default`` when absent; required when None)."""
        expected = f"a list of {length} finite numbers"
        if key not in table:
            if default is None:
                raise self.missing(where, key, expected)
            return default
        value = table[key]
        if not isinstance(value, list) or len(value) != length or not all(
            _is_number(v) and math.isfinite(float(v)) for v in value
        ):
            raise self.invalid(where, key, expected, value)
        return tuple(float(v) for v in value)

    def string(self, table: dict[str, Any], key: str, where: str,
               default: str | None = None) -> str:
        """A non-empty string (``default`` when absent; required when None)."""
        if key not in table:
            if default is None:
                raise self.missing(where, key, "a non-empty string")
            return default
        value = table[key]
        if not isinstance(value, str) or (not value and default is None):
            raise self.invalid(where, key, "a non-empty string" if default is None
                               else "a string", value)
        return value


def unknown_key(key: str, allowed: set[str] | frozenset[str] | list[str]) -> str:
    """``unknown key 'x' (did you mean 'y'? allowed: …)``: the words for a key not allowed."""
    names = sorted(allowed)
    close = difflib.get_close_matches(key, names, n=1)
    hint = f"did you mean '{close[0]}'? " if close else ""
    return f"unknown key '{key}' ({hint}allowed: {', '.join(names)})"
