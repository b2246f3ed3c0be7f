"""Seat-filter designs and parameter overrides: the one place where SalientSeat parameters enter
from a user (a designs file, ``--set``, a command's options) and are checked.

A designs file (``scenarios/designs.toml``, format in ``scenarios/README.md``) holds
``[designs.NAME]`` tables; each sets SalientSeat parameters by their FMU names (plus an optional
``description``). A weight family without an index applies to every link, so a design is
written once for any number of links: ``w_grav = 1.0`` sets ``w_grav[1]`` … ``w_grav[n]``; an
indexed key (``"w_acc[2]" = 1.0``) sets one link and wins over its family's value.

Reading a file checks its TOML and its tables; a design's parameters are checked only when the
design is used (:attr:`Design.parameters`), against the unit of the machine it runs on, so a
design written for four links does not stop a three-link machine from using the others.

:func:`check_parameters` is the one validation of parameter values: known names, numbers (an
``Integer`` parameter takes whole numbers only, a ``Boolean`` one ``true``/``false`` or 0/1), the
unit's min/max, and the pairs that must be ordered (the unit's own, ``StepModel.ordered``,
which its FMU also refuses) on the values the unit will run with (defaults, then the design,
then the overrides).
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from harness.errors import DesignError
from models.toml_checker import FieldChecker, read_toml, unknown_key

if TYPE_CHECKING:
    from models.fmu.step_model import StepModel, Variable

DEFAULT_DESIGNS = Path(__file__).resolve().parent.parent / "scenarios" / "designs.toml"

#: Weight families that take one value for every link (``w_grav = 1.0``).
LINK_FAMILIES = ("w_grav", "w_vel", "w_acc")

_INDEXED = re.compile(r"^(?P<family>[A-Za-z_]+)\[(?P<index>[0-9]+)\]$")


def _number(source: str, where: str, key: str, value: Any, var: Variable) -> float:
    """``value`` as the number parameter ``var`` takes, or an error saying what it takes
    (``key`` is the name the user wrote; the words are :class:`FieldChecker`'s)."""
    check = FieldChecker(source, DesignError)
    if var.type == "Boolean":
        if isinstance(value, bool):
            return 1.0 if value else 0.0
        if isinstance(value, int | float) and value in (0, 1):
            return float(value)
        raise check.invalid(where, key, "true or false (or 1/0)", value)
    if isinstance(value, bool) or not isinstance(value, int | float) \
            or not math.isfinite(float(value)):
        raise check.invalid(where, key, "a finite number", value)
    number = float(value)
    if var.type == "Integer" and number != round(number):
        raise check.invalid(where, key, "an integer", value)
    if (var.min is not None and number < var.min) or (var.max is not None and number > var.max):
        raise check.invalid(where, key, f"a number in [{var.min:g}, {var.max:g}]", value)
    return number


def _written_names(table: dict[str, Variable]) -> list[str]:
    """The parameters as a design writes them: a link family once by its name (``w_grav``),
    another indexed one once with its indices (``q_min[1…4]``), the others as they are."""
    indices: dict[str, list[str]] = {}
    for name in table:
        match = _INDEXED.match(name)
        family, index = (match["family"], match["index"]) if match else (name, "")
        indices.setdefault(family, []).append(index)
    return [family if family in LINK_FAMILIES or not found[0]
            else f"{family}[{found[0]}…{found[-1]}]" for family, found in indices.items()]


def _nearest(key: str, table: dict[str, Variable]) -> list[str]:
    """The parameter names nearest ``key``: the close ones, else the few that share its prefix
    up to the first underscore (``w_foo``: ``w_ext``, ``w_grav`` …)."""
    close = difflib.get_close_matches(key, [*table, *LINK_FAMILIES], n=3)
    prefix, underscore, _ = key.partition("_")
    if close or not underscore:
        return close
    return [name for name in _written_names(table) if name.startswith(f"{prefix}_")][:5]


def _unknown(source: str, where: str, key: str, table: dict[str, Variable]) -> DesignError:
    match = _INDEXED.match(key)
    family = match["family"] if match else key
    members = [name for name in table if name.split("[")[0] == family]
    if match and members:
        return DesignError(f"{source}: {where}: unknown parameter '{key}': this machine has"
                           f" {members[0]} … {members[-1]}")
    near = _nearest(key, table)
    hint = (f"did you mean {', '.join(near)}?" if near
            else "expected a SalientSeat parameter, listed in models/README.md under 'The"
            " SalientSeat FMU'")
    return DesignError(f"{source}: {where}: unknown parameter '{key}' ({hint})")


def _expanded(parameters: dict[str, Any], table: dict[str, Variable]) -> dict[str, Any]:
    """Families without an index spread over every link; indexed keys win over them."""
    out: dict[str, Any] = {}
    for key, value in parameters.items():
        if key in LINK_FAMILIES:
            out |= {name: value for name in table if name.startswith(f"{key}[")}
    out |= {key: value for key, value in parameters.items() if key not in LINK_FAMILIES}
    return out


def check_order(unit: StepModel, values: dict[str, float], given: set[str], source: str,
                where: str, labels: dict[str, str] | None = None) -> None:
    """Refuse ``values`` (every parameter of ``unit``) that break one of the unit's ordered
    pairs (``StepModel.ordered``, the pairs its FMU refuses); ``given`` are the names the user
    set (at least one of a pair must be, else the fault is not theirs); ``labels`` show a name
    as the user wrote it (an option such as ``--pass-hz``)."""
    labels = labels or {}
    for pair in unit.ordered:
        low, high = pair.low, pair.high
        if (low in given or high in given) and not pair.holds(values[low], values[high]):
            raise DesignError(
                f"{source}: {where}: '{labels.get(low, low)}' = {values[low]:g} must be"
                f" {pair.relation} '{labels.get(high, high)}' = {values[high]:g}")


def check_parameters(unit: StepModel, parameters: dict[str, Any], source: str, where: str,
                     base: dict[str, float] | None = None,
                     labels: dict[str, str] | None = None,
                     over: dict[str, float] | None = None) -> dict[str, float]:
    """``parameters`` checked against ``unit`` (module docstring) and returned as numbers.

    ``base`` holds values already set under these (a design's, below ``--set``), ``over``
    values that will replace them (a benchmark's conditioning); the ordered pairs are checked
    on what the unit runs with: its defaults, then ``base``, then ``parameters``, then
    ``over``. ``labels`` show a parameter as the user gave it (a command's option)."""
    labels = labels or {}
    table = {v.name: v for v in unit.parameters}
    out = {}
    for key, value in _expanded(parameters, table).items():
        if key not in table:
            raise _unknown(source, where, key, table)
        out[key] = _number(source, where, labels.get(key, key), value, table[key])
    effective = ({v.name: float(v.start) for v in unit.parameters} | (base or {}) | out
                 | (over or {}))
    check_order(unit, effective, set(out) - set(over or {}), source, where, labels)
    return out


@dataclass(frozen=True)
class Design:
    """A named set of SalientSeat parameter overrides, checked against ``unit`` when used."""

    name: str
    entries: dict[str, Any]
    unit: StepModel = field(repr=False)
    source: str = "<designs>"
    description: str = ""

    @cached_property
    def parameters(self) -> dict[str, float]:
        """The design's parameters for its unit (checked: :func:`check_parameters`)."""
        return check_parameters(self.unit, self.entries, self.source, f"design '{self.name}'")

    def parameters_under(self, over: dict[str, float]) -> dict[str, float]:
        """The design's parameters with ``over`` in place of its own (a benchmark's
        conditioning), the ordered pairs checked on those: a design's own conditioning that a
        benchmark replaces is not held against it."""
        return check_parameters(self.unit, self.entries, self.source, f"design '{self.name}'",
                                over=over) | over


def load_designs(unit: StepModel, path: str | Path = DEFAULT_DESIGNS) -> dict[str, Design]:
    """The designs of a designs file for ``unit``; each design's values are checked when it is
    used (module docstring)."""
    data = read_toml(path, DesignError, "designs")
    source = str(path)
    unknown = sorted(set(data) - {"designs"})
    if unknown:
        raise DesignError(f"{source}: top level: {unknown_key(unknown[0], ['designs'])}"
                          " (expected [designs.NAME] tables)")
    tables = data.get("designs")
    if not isinstance(tables, dict) or not tables:
        raise DesignError(f"{source}: expected at least one [designs.NAME] table")
    check = FieldChecker(source, DesignError)
    designs = {}
    for name, table in tables.items():
        where = f"design '{name}'"
        if not isinstance(table, dict):
            raise check.error(where, f"expected a table, got {table!r}")
        description = check.string(table, "description", where, default="")
        entries = {k: v for k, v in table.items() if k != "description"}
        designs[name] = Design(name, entries, unit, source, description)
    return designs


def unknown_design(path: str | Path, name: str, designs: dict[str, Design]) -> DesignError:
    """The error for a design ``name`` the designs file ``path`` does not have: the file, the
    closest name and the designs it has."""
    close = difflib.get_close_matches(name, list(designs), n=1)
    hint = f"did you mean '{close[0]}'? " if close else ""
    return DesignError(f"{path}: no design named '{name}' ({hint}have: {', '.join(designs)})")


def select_design(unit: StepModel, name: str, path: str | Path = DEFAULT_DESIGNS) -> Design:
    """The design ``name`` of a designs file, its parameters checked; an error naming the
    file, the designs it has and the closest name when there is no such design."""
    designs = load_designs(unit, path)
    if name not in designs:
        raise unknown_design(path, name, designs)
    design = designs[name]
    design.parameters  # noqa: B018 - checked now, where the design is chosen
    return design


def parsed_assignments(items: list[str]) -> dict[str, float | bool]:
    """``NAME=VALUE`` strings (the ``--set`` option) as a dict, not yet checked against a unit:
    numbers as floats, ``true``/``false`` as Booleans."""
    out: dict[str, float | bool] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise DesignError(f"--set {item}: expected NAME=VALUE")
        text = text.strip()
        if text.lower() in ("true", "false"):
            out[name.strip()] = text.lower() == "true"
            continue
        try:
            out[name.strip()] = float(text)
        except ValueError as exc:
            raise DesignError(f"--set {item}: expected a number, or true or false, got"
                              f" '{text}'") from exc
    return out


def parse_overrides(unit: StepModel, items: list[str],
                    base: dict[str, float] | None = None) -> dict[str, float]:
    """``--set`` strings as checked parameter overrides on top of ``base`` (a design's
    parameters)."""
    return check_parameters(unit, parsed_assignments(items), "--set", "override", base)
