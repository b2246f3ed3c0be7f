"""The machine's parameters as FMU variables: one naming scheme and one table for every unit.

Both units take the machine as run-time parameters (models/README.md §2), so one binary serves
any machine of the same number of links. Whatever unit a quantity appears in, it has the same
name, unit, range and description:

- per link i = 1..n: ``a_x[i]``, ``a_y[i]`` (vector to the next joint), ``c_x[i]``, ``c_y[i]``
  (mass centre), ``m[i]``, ``I[i]``; the joint range ``q_min[i]``, ``q_max[i]``;
- ``gravity``; the base ``k_b``, ``c_b``, ``q1_rest``; the tracks' ground contact
  ``track_length``, ``track_centre``;
- per actuated joint j = 2..n: ``k_h[j]``, ``c_h[j]`` (oil column), ``tau_relief[j]``,
  ``valve_lag[j]``, ``rate_max[j]``; and ``relief_time``;
- the bucket: ``bucket_width``, ``bucket_capacity``, ``dump_angle``;
- the base pitch inclinometer's position on link 1: ``inclinometer[1]``, ``inclinometer[2]``
  (at the seat point).

A unit takes the groups it needs (:func:`machine_variables`) and reads the chain's flat
parameter vector by these names (:func:`chain_vector`), never by offsets.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import casadi as ca

from models.fmu.step_model import Variable
from models.fmu.step_model import parameter as _par
from models.machine import Machine
from models.mechanics.chain import ChainParameters
from models.toml_checker import FieldChecker

GROUPS = ("chain", "ranges", "base", "base_rest", "tracks", "hydraulics", "bucket",
          "inclinometer")


def _chain(machine: Machine) -> list[Variable]:
    out = []
    for i, link in enumerate(machine.links, start=1):
        out += [
            _par(f"a_x[{i}]", f"{link.name}: vector to the next joint, x (link frame)",
                 link.a[0], "m", -100, 100),
            _par(f"a_y[{i}]", f"{link.name}: vector to the next joint, y (link frame)",
                 link.a[1], "m", -100, 100),
            _par(f"c_x[{i}]", f"{link.name}: mass centre, x (link frame)", link.c[0], "m",
                 -100, 100),
            _par(f"c_y[{i}]", f"{link.name}: mass centre, y (link frame)", link.c[1], "m",
                 -100, 100),
            _par(f"m[{i}]", f"{link.name}: mass", link.m, "kg", 1e-6, 1e9),
            _par(f"I[{i}]", f"{link.name}: moment of inertia about the mass centre", link.I,
                 "kg.m2", 1e-9, 1e12),
        ]
    out.append(_par("gravity", "gravitational acceleration", machine.gravity, "m/s2", 0, 100))
    return out


def _ranges(machine: Machine) -> list[Variable]:
    out = []
    for i, link in enumerate(machine.links, start=1):
        out += [
            _par(f"q_min[{i}]", f"{link.name}: lower end of the joint range", link.q_min, "rad",
                 -10, 10),
            _par(f"q_max[{i}]", f"{link.name}: upper end of the joint range", link.q_max, "rad",
                 -10, 10),
        ]
    return out


#: The fastest swing (Hz) of one link alone on a spring of the plant's declared ranges. The
#: chain's modes couple, and the tracks' and the bucket's one-sided contacts stiffen them, so
#: the whole plant's fastest dynamics lie well above one link's: with every spring at the
#: maximum this gives, halving the 0.5 ms sub-step changes bucket_impact's outputs by 1.3 % of
#: their range at most (the tracks' contact share), at 40 Hz by 27 %, at 100 Hz by 185 %. The
#: shipped machine's base rocks at 4.0 Hz on it alone, its bucket at 16.8 Hz.
FASTEST_MODE_HZ = 30.0


def spring_ranges(machine: Machine) -> dict[str, tuple[float, float]]:
    """The declared ranges of the machine's springs and dampers in every unit, ``k_b``, ``c_b``
    (the ground) and ``k_h[j]``, ``c_h[j]`` (the oil columns): up to the stiffness that swings
    link j alone (its inertia about joint j, the next links held only by their own springs) at
    :data:`FASTEST_MODE_HZ`, and the damping critical there, which is as far as the plant's
    sub-step resolves them (the plant refuses a machine file beyond them; the seat unit, whose
    base is A-stable, keeps a file's own value within its range). Stiffer or more damped springs
    leave the sub-step behind without a sign: on the shipped machine the plant rocked at 3
    rad/s² r.m.s. from ``k_b`` = 2e12 N·m/rad, and its bucket at 1000 rad/s² from ``k_h[4]`` =
    1e12, every output finite and ``status`` 0."""
    omega = 2.0 * math.pi * FASTEST_MODE_HZ
    out = {}
    for j, link in enumerate(machine.links, start=1):
        inertia = link.I + link.m * (link.c[0] ** 2 + link.c[1] ** 2)
        stiffness, damping = ("k_b", "c_b") if j == 1 else (f"k_h[{j}]", f"c_h[{j}]")
        out[stiffness] = (1e-6, inertia * omega**2)
        out[damping] = (0.0, 2.0 * inertia * omega)
    return out


def _widened(ranges: dict[str, tuple[float, float]], name: str,
             value: float) -> tuple[float, float]:
    """``name``'s range of :func:`spring_ranges`, widened to the file's own ``value`` (a unit
    never declares its start value out of range)."""
    low, high = ranges[name]
    return low, max(high, value)


def _base(machine: Machine) -> list[Variable]:
    ranges = spring_ranges(machine)
    return [
        _par("k_b", "base pitch stiffness of the ground under the tracks", machine.base.k_b,
             "N.m/rad", *_widened(ranges, "k_b", machine.base.k_b)),
        _par("c_b", "base pitch damping of the ground under the tracks", machine.base.c_b,
             "N.m.s/rad", *_widened(ranges, "c_b", machine.base.c_b)),
    ]


def _base_rest(machine: Machine) -> list[Variable]:
    return [
        _par("q1_rest", "base pitch at which the ground's spring is unloaded",
             machine.base.q1_rest, "rad", -1, 1),
    ]


def _tracks(machine: Machine) -> list[Variable]:
    from models.plant.tracks import tracks

    contact = tracks(machine)
    return [
        _par("track_length", "length of the tracks' contact with the ground", contact.length,
             "m", 1e-3, 100),
        _par("track_centre", "x of the tracks' contact centre ahead of the pivot",
             contact.centre, "m", -100, 100),
    ]


def _hydraulics(machine: Machine) -> list[Variable]:
    from models.plant.hydraulics import actuators

    hyd = actuators(machine)
    ranges = spring_ranges(machine)
    out = []
    for j in range(2, machine.n + 1):
        k, name = j - 2, machine.links[j - 1].name
        out += [
            _par(f"k_h[{j}]", f"{name}: oil-column stiffness at the joint", hyd.stiffness[k],
                 "N.m/rad", *_widened(ranges, f"k_h[{j}]", hyd.stiffness[k])),
            _par(f"c_h[{j}]", f"{name}: oil-column damping at the joint", hyd.damping[k],
                 "N.m.s/rad", *_widened(ranges, f"c_h[{j}]", hyd.damping[k])),
            _par(f"tau_relief[{j}]", f"{name}: relief-pressure torque limit",
                 hyd.relief_torque[k], "N.m", 1e-6, 1e12),
            _par(f"valve_lag[{j}]", f"{name}: valve time constant", hyd.valve_lag[k], "s",
                 1e-6, 10),
            _par(f"rate_max[{j}]", f"{name}: joint rate at full pump flow", hyd.max_rate[k],
                 "rad/s", 1e-6, 100),
        ]
    out.append(_par("relief_time", "time in which the relief valve sheds excess oil",
                    hyd.relief_time, "s", 1e-6, 10))
    return out


#: The declared range of ``bucket_capacity`` (m³).
BUCKET_CAPACITY_RANGE = (1e-6, 1e3)


def _bucket(machine: Machine) -> list[Variable]:
    return [
        _par("bucket_width", "bucket cutting width", machine.bucket.width, "m", 1e-3, 100),
        _par("bucket_capacity", "bucket heaped capacity", machine.bucket.capacity, "m3",
             *BUCKET_CAPACITY_RANGE),
        _par("dump_angle", "absolute bucket angle phi_n above which the payload flows out",
             machine.bucket.dump_angle, "rad", -10, 10),
    ]


def _inclinometer(machine: Machine) -> list[Variable]:
    return [
        _par(f"inclinometer[{axis + 1}]", "base pitch inclinometer's position on link 1 (link"
             f" frame), component {axis + 1}", machine.seat.point[axis], "m", -100, 100)
        for axis in (0, 1)
    ]


_MAKERS: dict[str, Callable[[Machine], list[Variable]]] = {
    "chain": _chain, "ranges": _ranges, "base": _base, "base_rest": _base_rest,
    "tracks": _tracks, "hydraulics": _hydraulics,
    "bucket": _bucket, "inclinometer": _inclinometer,
}


def machine_variables(machine: Machine, groups: tuple[str, ...]) -> tuple[Variable, ...]:
    """The machine's parameters of ``groups`` (of :data:`GROUPS`), in that order, with the
    machine's values as their defaults."""
    unknown = [g for g in groups if g not in _MAKERS]
    if unknown:
        raise ValueError(f"no machine parameter group '{unknown[0]}' (known: {GROUPS})")
    return tuple(v for group in groups for v in _MAKERS[group](machine))


def chain_names(n: int) -> list[str]:
    """The names of the chain's parameters in the order of :class:`ChainParameters`'s flat
    vector: ``a`` link by link (x, y), ``c`` likewise, ``m``, ``I``, ``gravity``."""
    names = [f"a_{axis}[{i}]" for i in range(1, n + 1) for axis in "xy"]
    names += [f"c_{axis}[{i}]" for i in range(1, n + 1) for axis in "xy"]
    names += [f"m[{i}]" for i in range(1, n + 1)] + [f"I[{i}]" for i in range(1, n + 1)]
    names.append("gravity")
    assert len(names) == ChainParameters.size(n)
    return names


def chain_vector(parameter: Callable[[str], ca.SX], n: int) -> ca.SX:
    """The chain's flat parameter vector from a unit's parameters, looked up by name."""
    return ca.vertcat(*[parameter(name) for name in chain_names(n)])


def joint_names(prefix: str, n: int, first: int = 1) -> list[str]:
    """``prefix[first] … prefix[n]`` (e.g. ``q_min[1]…``, ``k_h[2]…``)."""
    return [f"{prefix}[{i}]" for i in range(first, n + 1)]


#: Where each per-link parameter is written in a link's table (field, component or None).
_LINK_FIELDS: dict[str, tuple[str, int | None]] = {
    "a_x": ("a", 1), "a_y": ("a", 2), "c_x": ("c", 1), "c_y": ("c", 2), "m": ("m", None),
    "I": ("I", None), "q_min": ("q_min", None), "q_max": ("q_max", None),
}
#: Where each per-actuated-joint parameter is written in ``[hydraulics]`` (a list over 2..n).
_JOINT_FIELDS = {"k_h": "stiffness", "c_h": "damping", "tau_relief": "relief_torque",
                 "valve_lag": "valve_lag", "rate_max": "max_rate"}
#: Where each machine-wide parameter is written: (table, field); "" is the top level.
_SCALAR_FIELDS = {
    "gravity": ("", "gravity"), "k_b": ("base", "k_b"), "c_b": ("base", "c_b"),
    "q1_rest": ("base", "q1_rest"), "track_length": ("base", "track_length"),
    "track_centre": ("base", "track_centre"), "relief_time": ("hydraulics", "relief_time"),
    "bucket_width": ("bucket", "width"), "bucket_capacity": ("bucket", "capacity"),
    "dump_angle": ("bucket", "dump_angle"),
}


def _family(name: str) -> tuple[str, int | None]:
    """``"a_x[2]"`` → ``("a_x", 2)``; ``"gravity"`` → ``("gravity", None)``."""
    family, _, index = name.partition("[")
    return family, int(index.rstrip("]")) if index else None


def _given(machine: Machine, table: str, field: str) -> bool:
    """Whether the machine file gives ``table.field`` (the plant derives what it leaves out)."""
    if table == "hydraulics":
        return machine.hydraulics is not None and getattr(machine.hydraulics, field) is not None
    if field in ("track_length", "track_centre"):
        return getattr(machine.base, field) is not None
    return True


def file_field(machine: Machine, name: str) -> tuple[str, str, bool]:
    """Where in ``machine``'s file a machine parameter (FMU ``name``) is written: its place,
    its field and whether the file gives it (the plant derives what it leaves out), e.g.
    ``("links[2] (boom)", "a[1]", True)`` for ``a_x[2]``."""
    family, index = _family(name)
    if family in _LINK_FIELDS and index is not None:
        field, component = _LINK_FIELDS[family]
        where = f"links[{index}] ({machine.links[index - 1].name})"
        return where, field if component is None else f"{field}[{component}]", True
    if family == "inclinometer":
        return "seat", f"point[{index}]", True
    if family in _JOINT_FIELDS and index is not None:
        field = _JOINT_FIELDS[family]
        return (f"hydraulics ({machine.links[index - 1].name})", f"{field}[{index - 1}]",
                _given(machine, "hydraulics", field))
    place, field = _SCALAR_FIELDS[family]
    return place, field, _given(machine, place, field)


def check_parameter_ranges(machine: Machine, check: FieldChecker) -> None:
    """Every machine parameter's value within the range its FMU variable declares (FMI asks
    ``min <= start <= max``; a ``--set`` or a design is held to the same range): ``check``'s
    error naming the file's place and field, the range and the parameter otherwise."""
    for variable in machine_variables(machine, GROUPS):
        lo = -math.inf if variable.min is None else variable.min
        hi = math.inf if variable.max is None else variable.max
        if variable.start is None or lo <= variable.start <= hi:
            continue
        where, field, given = file_field(machine, variable.name)
        origin = "" if given else ", derived from the chain (the file leaves it out)"
        raise check.error(
            where, f"field '{field}': expected a number from {lo:g} to {hi:g} (FMU parameter"
            f" '{variable.name}'), got {variable.start!r}{origin}")
