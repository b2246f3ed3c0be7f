"""Machine files: load, validate, and hold an immutable planar serial chain (``models/README.md``
§2; the file format in ``scenarios/README.md``).

A machine file is TOML with ``name``, ``gravity``, a ``[base]`` table (the ground's rotational
spring-damper under the tracks), a ``[seat]`` table and one ``[[links]]`` table per link. Every
error names the file, the link and the field, and says what was expected. Every value the units
take as a parameter is held to the range its FMU variable declares
(:func:`models.machine_parameters.check_parameter_ranges`), so no FMU is built with a start
value outside its own ``min``/``max``.

Two optional tables describe the machine for the plant (``models/README.md`` §6):

- ``[hydraulics]``: the actuators of joints 2..n, each a list of n − 1 numbers in joint order:
  ``stiffness`` (oil column as a rotational spring at the joint, N·m/rad), ``damping``
  (N·m·s/rad), ``relief_torque`` (N·m), ``valve_lag`` (s), ``max_rate`` (rad/s, the pump's flow
  limit); and ``relief_time`` (s, one number: how fast the relief valve sheds oil, default
  0.01). Every field is optional: what the table (or the whole table) leaves out,
  :func:`models.plant.hydraulics.actuators` derives from the chain (documented there).
- ``[bucket]``: ``width`` (m, default 0.8), ``capacity`` (m³, default 0.5) and ``dump_angle``
  (rad, default −1.2: the absolute bucket angle ``phi_n`` above which the payload flows out).

``[base]`` may also give the tracks' ground contact for the plant: ``track_length`` (m) and
``track_centre`` (m, the x of the contact's centre ahead of the pivot); without them
:func:`models.plant.tracks.tracks` applies its documented defaults.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from models.errors import UserError
from models.toml_checker import FieldChecker, read_toml

#: The shipped machine files, and the default one.
MACHINES_DIR = Path(__file__).parent / "machines"
DEFAULT_MACHINE = MACHINES_DIR / "sk135sr5.toml"

#: Range of the passive base pitch when a machine file gives none (rad).
DEFAULT_BASE_PITCH_RANGE = (-0.2, 0.2)


class MachineFileError(UserError):
    """A machine file that cannot be used; the message names file, place and field."""


@dataclass(frozen=True)
class Link:
    """One rigid link: ``a`` to the next joint and ``c`` to the mass centre, in the link frame."""

    name: str
    a: tuple[float, float]
    c: tuple[float, float]
    m: float
    I: float
    q_min: float
    q_max: float


@dataclass(frozen=True)
class Base:
    """The ground under the tracks as a rotational spring-damper at joint 1 (``models/README.md``
    §4)."""

    k_b: float
    c_b: float
    q1_rest: float
    q_nominal: tuple[float, ...]
    track_length: float | None = None
    track_centre: float | None = None


@dataclass(frozen=True)
class Seat:
    """The operator's seat on link 1: ``point`` is the L5/S1 reference, link-1 frame (m)."""

    point: tuple[float, float]


@dataclass(frozen=True)
class Hydraulics:
    """Hydraulic actuators of joints 2..n (one entry per actuated joint, in joint order).

    A field the machine file leaves out is None here and takes the default that
    :func:`models.plant.hydraulics.actuators` derives from the chain.
    """

    stiffness: tuple[float, ...] | None = None
    damping: tuple[float, ...] | None = None
    relief_torque: tuple[float, ...] | None = None
    valve_lag: tuple[float, ...] | None = None
    max_rate: tuple[float, ...] | None = None
    relief_time: float = 0.01


@dataclass(frozen=True)
class Bucket:
    """The bucket as a soil container: cutting width, heaped capacity, dump angle (``phi_n``)."""

    width: float = 0.8
    capacity: float = 0.5
    dump_angle: float = -1.2


@dataclass(frozen=True)
class Machine:
    """An immutable planar serial chain with its base compliance and seat geometry."""

    name: str
    gravity: float
    links: tuple[Link, ...]
    base: Base
    seat: Seat
    source: str = "<memory>"
    hydraulics: Hydraulics | None = None
    bucket: Bucket = Bucket()

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def a(self) -> np.ndarray:
        return np.array([link.a for link in self.links], dtype=float)

    @property
    def c(self) -> np.ndarray:
        return np.array([link.c for link in self.links], dtype=float)

    @property
    def m(self) -> np.ndarray:
        return np.array([link.m for link in self.links], dtype=float)

    @property
    def I(self) -> np.ndarray:
        return np.array([link.I for link in self.links], dtype=float)

    @property
    def q_min(self) -> np.ndarray:
        return np.array([link.q_min for link in self.links], dtype=float)

    @property
    def q_max(self) -> np.ndarray:
        return np.array([link.q_max for link in self.links], dtype=float)

    def chain_parameters(self) -> np.ndarray:
        """The flat parameter vector of :func:`models.mechanics.chain.chain_parameter_symbols`.

        Layout: ``a`` (2n, row by row), ``c`` (2n), ``m`` (n), ``I`` (n), ``gravity`` (1).
        """
        return np.concatenate(
            [self.a.ravel(), self.c.ravel(), self.m, self.I, [self.gravity]]
        )


_TOP_KEYS = {"name", "gravity", "base", "seat", "links", "hydraulics", "bucket"}
_LINK_KEYS = {"name", "a", "c", "m", "I", "q_min", "q_max"}
_BASE_KEYS = {"k_b", "c_b", "q1_rest", "q_nominal", "track_length", "track_centre"}
_SEAT_KEYS = {"point"}
_HYDRAULIC_LISTS = ("stiffness", "damping", "relief_torque", "valve_lag", "max_rate")
_HYDRAULIC_KEYS = {*_HYDRAULIC_LISTS, "relief_time"}
_BUCKET_KEYS = {"width", "capacity", "dump_angle"}


def _link(check: FieldChecker, table: Any, index: int) -> Link:
    where = f"links[{index + 1}]"
    if isinstance(table, dict) and isinstance(table.get("name"), str):
        where += f" ({table['name']})"
    table = check.keys(table, _LINK_KEYS, where)
    name = check.string(table, "name", where)
    if index > 0:  # an actuated joint: its range is required
        q_min = check.number(table, "q_min", where)
        q_max = check.number(table, "q_max", where)
    else:
        q_min = check.number(table, "q_min", where, default=DEFAULT_BASE_PITCH_RANGE[0])
        q_max = check.number(table, "q_max", where, default=DEFAULT_BASE_PITCH_RANGE[1])
    if not q_min < q_max:
        raise check.invalid(where, "q_max", f"a number greater than q_min = {q_min}", q_max)
    return Link(
        name=name,
        a=check.vector(table, "a", where, 2),
        c=check.vector(table, "c", where, 2),
        m=check.number(table, "m", where, positive=True),
        I=check.number(table, "I", where, positive=True),
        q_min=q_min,
        q_max=q_max,
    )


def _hydraulics(check: FieldChecker, data: dict[str, Any], n: int) -> Hydraulics | None:
    if "hydraulics" not in data:
        return None
    if n < 2:
        raise check.error("hydraulics", f"a machine of {n} link has no actuated joints (the"
                          " actuators are those of joints 2..n); leave the table out")
    table = check.table(data, "hydraulics", _HYDRAULIC_KEYS)
    lists: dict[str, tuple[float, ...] | None] = {}
    for field in _HYDRAULIC_LISTS:
        if field not in table:
            lists[field] = None  # derived from the chain (models.plant.hydraulics.actuators)
            continue
        values = check.vector(table, field, "hydraulics", n - 1)
        zero_allowed = field == "damping"
        if any(v < 0.0 or (v == 0.0 and not zero_allowed) for v in values):
            kind = "non-negative" if zero_allowed else "positive"
            raise check.invalid("hydraulics", field, f"a list of {n - 1} {kind} numbers",
                                list(values))
        lists[field] = values
    return Hydraulics(
        **lists,
        relief_time=check.number(table, "relief_time", "hydraulics", positive=True,
                                 default=Hydraulics.relief_time),
    )


def _bucket(check: FieldChecker, data: dict[str, Any]) -> Bucket:
    table = check.table(data, "bucket", _BUCKET_KEYS)
    return Bucket(
        width=check.number(table, "width", "bucket", positive=True, default=Bucket.width),
        capacity=check.number(
            table, "capacity", "bucket", positive=True, default=Bucket.capacity
        ),
        dump_angle=check.number(table, "dump_angle", "bucket", default=Bucket.dump_angle),
    )


def _check_nominal_pose(check: FieldChecker, links: tuple[Link, ...],
                        q_nominal: tuple[float, ...]) -> None:
    """Every joint of ``q_nominal`` within its link's range: the plant starts there when a
    scenario gives no ``[start]``."""
    for i, (link, q) in enumerate(zip(links, q_nominal, strict=True), start=1):
        if not link.q_min <= q <= link.q_max:
            raise check.invalid(
                "base", f"q_nominal[{i}]",
                f"an angle within joint {i}'s ({link.name}) range {link.q_min:g} … "
                f"{link.q_max:g} rad", q)


def machine_from_dict(data: dict[str, Any], source: str = "<memory>") -> Machine:
    """Validate a parsed machine file and return the :class:`Machine` it describes."""
    check = FieldChecker(source, MachineFileError)
    data = check.keys(data, _TOP_KEYS, "")
    name = check.string(data, "name", "", default=Path(source).stem)
    gravity = check.number(data, "gravity", "", positive=True)
    raw_links = data.get("links")
    if not isinstance(raw_links, list) or not raw_links:
        raise check.invalid("", "links", "at least one [[links]] table", raw_links)
    links = tuple(_link(check, table, i) for i, table in enumerate(raw_links))
    n = len(links)

    if "base" not in data:
        raise check.error("", "missing table [base] (k_b, c_b)")
    base_table = check.table(data, "base", _BASE_KEYS)
    base = Base(
        k_b=check.number(base_table, "k_b", "base", positive=True),
        c_b=check.number(base_table, "c_b", "base", positive=True),
        q1_rest=check.number(base_table, "q1_rest", "base", default=0.0),
        q_nominal=check.vector(base_table, "q_nominal", "base", n, default=(0.0,) * n),
        track_length=(check.number(base_table, "track_length", "base", positive=True)
                      if "track_length" in base_table else None),
        track_centre=(check.number(base_table, "track_centre", "base")
                      if "track_centre" in base_table else None),
    )
    _check_nominal_pose(check, links, base.q_nominal)
    if "seat" not in data:
        raise check.error("", "missing table [seat] (point)")
    seat_table = check.table(data, "seat", _SEAT_KEYS)
    seat = Seat(point=check.vector(seat_table, "point", "seat", 2))
    machine = Machine(
        name=name, gravity=gravity, links=links, base=base, seat=seat, source=source,
        hydraulics=_hydraulics(check, data, n), bucket=_bucket(check, data),
    )
    from models.machine_parameters import check_parameter_ranges  # it imports this module

    check_parameter_ranges(machine, check)
    return machine


def load_machine(path: str | Path = DEFAULT_MACHINE) -> Machine:
    """Read and validate a machine file (TOML)."""
    return machine_from_dict(read_toml(path, MachineFileError, "machine"), source=str(path))
