"""Scenario files: load and validate (format: ``scenarios/README.md``).

A scenario is TOML. Top level: ``machine`` (a name in ``models/machines`` without ``.toml``, or
a path relative to the scenario file), ``duration`` (s), ``seed`` (integer), optional
``description``; tables ``[soil]`` and ``[noise]`` (every field optional, defaults in
:class:`models.plant.soil.Soil` and :class:`models.plant.sensors.SensorNoise`), ``[base]``
(``k_b`` N·m/rad, ``c_b`` N·m·s/rad: the ground under the tracks at this site, for the plant
only; default the machine file's, which is what the seat unit is told), ``[driver]``
(``gain`` 1/s, ``max_accel`` rad/s²), ``[start]`` (``q`` or ``q_deg``: joints 2..n, default the
machine's ``q_nominal``; and ``payload`` kg),
an optional ``[repeat]`` (``period`` s, ``count``: the timeline is one cycle, run ``count``
times, each cycle starting ``period`` seconds after the last) and the ``[[timeline]]`` of
operator targets: each a move from the previous target to ``q`` (rad) or ``q_deg`` (degrees),
joints 2..n, between ``t_start`` and ``t_end`` (s, from the start of the cycle).

``[acceptance.DESIGN]`` tables (limits on a design's scores) are left to
:mod:`harness.studies.acceptance`, which validates them.

Every error names the file, the place (table, timeline entry, joint) and what was expected.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from harness.errors import ScenarioError
from models.errors import UserError
from models.machine import MACHINES_DIR, Machine, MachineFileError, load_machine
from models.machine_parameters import spring_ranges
from models.plant.model import PAYLOAD_RANGE
from models.plant.sensors import NOISE_FIELDS, NOISE_RANGES, SIGNED_NOISE_FIELDS, SensorNoise
from models.plant.soil import SIGNED_SOIL_FIELDS, SOIL_FIELDS, SOIL_RANGES, Soil
from models.toml_checker import FieldChecker, read_toml, recorded_toml

SCENARIOS_DIR = Path(__file__).resolve().parent.parent / "scenarios"

#: Largest seed the noise generator takes (its modulus minus 2).
MAX_SEED = 2**31 - 2

#: Longest scenario (s). A run keeps every 5 ms sample of its signals (about 70 columns for a
#: 4-link machine) in memory, about 0.4 GB per simulated hour before it is written and scored;
#: longer stretches of operation are split into several scenarios (or soaked through the FMU
#: from C, ``salient-seat soak``, which keeps no record).
MAX_DURATION_S = 3600.0
WHY_MAX_DURATION = ("a run keeps every 5 ms sample of its signals in memory (about 0.4 GB per"
                    " hour); split longer operation into several scenarios, or use"
                    " 'salient-seat soak' for hours of operation without a record")

_TOP_KEYS = {"description", "machine", "duration", "seed", "soil", "noise", "base", "driver",
             "start", "repeat", "timeline", "acceptance"}
_DRIVER_KEYS = {"gain", "max_accel", "deadband"}
_START_KEYS = {"q", "q_deg", "payload"}
_REPEAT_KEYS = {"period", "count"}
_MOVE_KEYS = {"t_start", "t_end", "q", "q_deg", "note"}
_NOISE_KEYS = set(NOISE_FIELDS) - {"seed"}
#: Why the soil's and the sensors' values are bounded: the plant FMU refuses what lies beyond.
WHY_PLANT_RANGE = "the ExcavatorPlant FMU's declared range (models/README.md §6)"
_POSITIVE_SOIL = {"density", "cut_speed", "bearing"}


@dataclass(frozen=True)
class SiteGround:
    """The ground under the tracks where the scenario plays (the plant's ``k_b``, ``c_b``)."""

    k_b: float
    c_b: float


#: The fields of a scenario's ``[base]``: plant parameters of the machine file's ``[base]``.
BASE_FIELDS = tuple(f.name for f in fields(SiteGround))


@dataclass(frozen=True)
class DriverSettings:
    """How the simulated operator tracks the timeline (see :mod:`harness.simulation.driver`)."""

    gain: float = 2.0
    max_accel: float = 4.0
    deadband: float = 0.01


@dataclass(frozen=True)
class Move:
    """A smooth move of joints 2..n to ``q`` between ``t_start`` and ``t_end`` (absolute s)."""

    t_start: float
    t_end: float
    q: tuple[float, ...]


@dataclass(frozen=True)
class Repeat:
    """The timeline as one cycle of ``period`` seconds, run ``count`` times."""

    period: float
    count: int


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``cycle`` is the timeline as written; :meth:`moves` expands it."""

    name: str
    source: str
    description: str
    machine: Machine
    duration: float
    seed: int
    soil: Soil
    noise: SensorNoise
    ground: SiteGround
    driver: DriverSettings
    start_q: tuple[float, ...]
    start_payload: float
    cycle: tuple[Move, ...]
    repeat: Repeat | None

    def moves(self) -> tuple[Move, ...]:
        """Every move in absolute time, repetitions expanded, those starting after the end
        of the scenario left out."""
        if self.repeat is None:
            return self.cycle
        cycles = min(self.repeat.count, math.ceil(self.duration / self.repeat.period))
        out = []
        for k in range(cycles):
            shift = k * self.repeat.period
            out += [Move(m.t_start + shift, m.t_end + shift, m.q) for m in self.cycle]
        return tuple(m for m in out if m.t_start < self.duration)

    def plant_overrides(self) -> dict[str, float]:
        """The plant's parameters (FMU names) this scenario sets: soil, noise, the ground under
        the tracks, seed, start."""
        out = {f"soil_{f.name}": getattr(self.soil, f.name) for f in fields(Soil)}
        out |= asdict(self.ground)
        out |= {NOISE_FIELDS[key][0]: getattr(self.noise, key) for key in NOISE_FIELDS}
        out["seed"] = float(self.seed)
        for j, value in enumerate(self.start_q, start=2):
            out[f"q_init[{j}]"] = value
        out["payload_init"] = self.start_payload
        return out


def _angles(check: FieldChecker, table: dict[str, Any], where: str, machine: Machine
            ) -> tuple[float, ...]:
    """``q`` (rad) or ``q_deg`` (degrees) for joints 2..n, inside the joint limits."""
    given = [key for key in ("q", "q_deg") if key in table]
    if len(given) != 1:
        what = "both" if given else "neither"
        raise check.error(where, f"expected exactly one of 'q' (rad) or 'q_deg' (degrees)"
                          f" for joints 2..{machine.n}, got {what}")
    key = given[0]
    values = check.vector(table, key, where, machine.n - 1)
    scale = math.pi / 180.0 if key == "q_deg" else 1.0
    out = []
    for j, value in enumerate(values, start=2):
        link = machine.links[j - 1]
        angle = value * scale
        if not link.q_min <= angle <= link.q_max:
            unit, show = ("°", 1.0 / scale) if key == "q_deg" else (" rad", 1.0)
            raise check.error(
                where, f"field '{key}', joint {j} ({link.name}): {value}{unit} is beyond"
                f" the joint limits [{link.q_min * show:.4g}{unit}, {link.q_max * show:.4g}"
                f"{unit}]")
        out.append(angle)
    return tuple(out)


def _machine(check: FieldChecker, data: dict[str, Any], folder: Path) -> Machine:
    available = ", ".join(sorted(p.stem for p in MACHINES_DIR.glob("*.toml")))
    expected = f"a machine name ({available}) or a path to a machine file (.toml)"
    if "machine" not in data:
        raise check.missing("", "machine", expected)
    value = data["machine"]
    if not isinstance(value, str) or not value:
        raise check.invalid("", "machine", expected, value)
    for path in (MACHINES_DIR / f"{value}.toml", folder / value):
        if path.is_file():
            try:
                return load_machine(path)
            except MachineFileError as exc:
                raise check.error("", f"field 'machine': {exc}") from exc
    raise check.error("", f"field 'machine': no machine file '{value}' (expected {expected})")


def _timeline(check: FieldChecker, data: dict[str, Any], machine: Machine,
              horizon: float, horizon_name: str) -> tuple[Move, ...]:
    raw = data.get("timeline")
    if not isinstance(raw, list) or not raw or not all(isinstance(m, dict) for m in raw):
        raise check.error("", "field 'timeline': expected at least one [[timeline]] table"
                          " (t_start, t_end, q or q_deg)")
    moves: list[Move] = []
    for i, entry in enumerate(raw, start=1):
        where = f"timeline[{i}]"
        check.keys(entry, _MOVE_KEYS, where)
        t0 = check.number(entry, "t_start", where, non_negative=True)
        t1 = check.number(entry, "t_end", where)
        if t1 <= t0:
            raise check.error(where, f"field 't_end': expected a time after t_start = {t0} s,"
                              f" got {t1} s")
        if t1 > horizon:
            raise check.error(where, f"field 't_end': expected at most the {horizon_name}"
                              f" ({horizon} s), got {t1} s")
        if moves:
            last = moves[-1]
            if t0 < last.t_start:
                raise check.error(where, f"timeline out of order: starts at {t0} s, before"
                                  f" timeline[{i - 1}] (starts at {last.t_start} s); expected"
                                  " entries in time order")
            if t0 < last.t_end:
                raise check.error(where, f"overlaps timeline[{i - 1}]: starts at {t0} s,"
                                  f" before timeline[{i - 1}] ends at {last.t_end} s")
        moves.append(Move(t0, t1, _angles(check, entry, where, machine)))
    return tuple(moves)


def scenario_from_dict(data: dict[str, Any], source: str, folder: Path,
                       machine: Machine | None = None) -> Scenario:
    """Validate a parsed scenario file and return the :class:`Scenario` it describes.

    ``machine`` replaces the machine the file names (``salient-seat run --machine``); the
    timeline and start pose are then checked against it."""
    check = FieldChecker(source, ScenarioError)
    check.keys(data, _TOP_KEYS, "")
    if machine is None:
        machine = _machine(check, data, folder)
    if machine.n < 2:
        raise check.error("", f"field 'machine': {machine.source} has {machine.n} link; the"
                          " plant needs a machine with actuated joints (at least 2 links)")
    duration = check.number(data, "duration", "", positive=True, maximum=MAX_DURATION_S,
                            why=WHY_MAX_DURATION)
    seed = check.integer(data, "seed", "", 0, MAX_SEED, default=1)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise check.invalid("", "description", "a string", description)

    soil_table = check.table(data, "soil", set(SOIL_FIELDS), "soil")
    soil = Soil(**{
        key: check.number(soil_table, key, "soil", getattr(Soil(), key),
                          positive=key in _POSITIVE_SOIL,
                          non_negative=key not in SIGNED_SOIL_FIELDS,
                          minimum=SOIL_RANGES[key][0], maximum=SOIL_RANGES[key][1],
                          why=WHY_PLANT_RANGE)
        for key in SOIL_FIELDS
    })
    noise_table = check.table(data, "noise", _NOISE_KEYS, "noise")
    noise = SensorNoise(seed=float(seed), **{
        key: check.number(noise_table, key, "noise", getattr(SensorNoise(), key),
                          non_negative=key not in SIGNED_NOISE_FIELDS,
                          minimum=NOISE_RANGES[key][0], maximum=NOISE_RANGES[key][1],
                          why=WHY_PLANT_RANGE)
        for key in sorted(_NOISE_KEYS)
    })
    base_table = check.table(data, "base", set(BASE_FIELDS), "base")
    springs = spring_ranges(machine)
    ground = SiteGround(**{
        key: check.number(base_table, key, "base", getattr(machine.base, key),
                          positive=key == "k_b", non_negative=True,
                          maximum=springs[key][1], why=WHY_PLANT_RANGE)
        for key in ("k_b", "c_b")
    })
    driver_table = check.table(data, "driver", _DRIVER_KEYS, "driver")
    driver = DriverSettings(
        gain=check.number(driver_table, "gain", "driver", DriverSettings.gain,
                          non_negative=True),
        max_accel=check.number(driver_table, "max_accel", "driver", DriverSettings.max_accel,
                               positive=True),
        deadband=check.number(driver_table, "deadband", "driver", DriverSettings.deadband,
                              non_negative=True),
    )
    start_table = check.table(data, "start", _START_KEYS, "start")
    if "q" in start_table or "q_deg" in start_table:
        start_q = _angles(check, start_table, "start", machine)
    else:
        start_q = tuple(machine.base.q_nominal[1:])
    start_payload = check.number(start_table, "payload", "start", 0.0, non_negative=True,
                                 maximum=PAYLOAD_RANGE[1], why=WHY_PLANT_RANGE)

    repeat = None
    if "repeat" in data:
        repeat_table = check.table(data, "repeat", _REPEAT_KEYS)
        repeat = Repeat(
            period=check.number(repeat_table, "period", "repeat", positive=True),
            count=check.integer(repeat_table, "count", "repeat", 1, 1_000_000),
        )
        cycle = _timeline(check, data, machine, repeat.period, "repeat period")
    else:
        cycle = _timeline(check, data, machine, duration, "scenario duration")
    return Scenario(
        name=Path(source).stem, source=source, description=description, machine=machine,
        duration=duration, seed=seed, soil=soil, noise=noise, ground=ground, driver=driver,
        start_q=start_q, start_payload=start_payload, cycle=cycle, repeat=repeat,
    )


def scenario_names() -> list[str]:
    """Names of the scenarios in ``scenarios/`` (TOML files with a ``[[timeline]]``; the folder
    also holds other tables, such as seat-filter designs)."""
    names = []
    for path in sorted(SCENARIOS_DIR.glob("*.toml")):
        try:
            if "timeline" in tomllib.loads(path.read_text(encoding="utf-8")):
                names.append(path.stem)
        except (OSError, tomllib.TOMLDecodeError):
            continue
    return names


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario's file: an existing path, or a name in ``scenarios/`` (``.toml`` optional)."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.is_dir():
        raise ScenarioError(f"{name_or_path}: is a folder, not a scenario file (expected a"
                            " scenario's .toml file or the name of one in scenarios/)")
    for candidate in (SCENARIOS_DIR / f"{name_or_path}.toml", SCENARIOS_DIR / str(name_or_path)):
        if candidate.is_file():
            return candidate
    known = ", ".join(scenario_names())
    raise ScenarioError(f"{name_or_path}: no such scenario file (expected a path or one of:"
                        f" {known})")


def scenario_name(name_or_path: str | Path) -> str:
    """One name per scenario file, however it was given: a shipped scenario's name
    (``bucket_impact`` for ``bucket_impact``, ``scenarios/bucket_impact.toml`` or its absolute
    path), any other file's absolute path (so a case's key does not depend on the folder it
    was given from)."""
    path = scenario_path(name_or_path).resolve()
    return path.stem if path.parent == SCENARIOS_DIR.resolve() else str(path)


def load_scenario(name_or_path: str | Path, machine: Machine | None = None) -> Scenario:
    """Read and validate a scenario file (a path, or a name in ``scenarios/``); ``machine``
    replaces the one the file names (:func:`scenario_from_dict`)."""
    path = scenario_path(name_or_path)
    data = read_toml(path, ScenarioError, "scenario")
    return scenario_from_dict(data, str(path), path.parent, machine)


#: The field of ``run.json`` holding the scenario file's text (:func:`scenario_record`).
SCENARIO_TEXT = "scenario_toml"


def scenario_record(scenario: Scenario) -> dict[str, str]:
    """``scenario_toml``: the text of the file ``scenario`` was read from, when that text
    still gives exactly ``scenario`` (not for a scenario varied in memory), so a run carries
    the scenario it ran and is reported on it whatever happens to the file since."""
    path = Path(scenario.source)
    if not path.is_file():
        return {}
    text = path.read_text(encoding="utf-8")
    try:
        again = scenario_from_dict(tomllib.loads(text), str(path), path.parent,
                                   scenario.machine)
    except (tomllib.TOMLDecodeError, UserError):
        return {}
    return {SCENARIO_TEXT: text} if again == scenario else {}


def recorded_scenario(meta: dict[str, Any], machine: Machine, source: str) -> Scenario | None:
    """The scenario a run recorded (:func:`scenario_record`), on the run's own ``machine``;
    None when the run recorded none. ``source`` names the run's ``run.json`` in errors."""
    data = recorded_toml(meta, SCENARIO_TEXT, source, ScenarioError, "scenario")
    if data is None:
        return None
    where = f"{source}: field '{SCENARIO_TEXT}'"
    recorded = str(meta.get("scenario_file") or where)
    scenario = scenario_from_dict(data, f"{where} (recorded from {recorded})",
                                  Path(recorded).parent, machine)
    return replace(scenario, source=recorded)
