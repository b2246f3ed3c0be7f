"""The plant's parameters declare their domains (a range, an FMI type), the FMU refuses a value
beyond them by name when it is set, and within them every output stays finite."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from harness.scenario import load_scenario, scenario_names
from models.machine import load_machine
from models.plant.model import STATUS_INPUT_HELD, STATUS_STATE_HELD, output_names, plant_model
from models.plant.sensors import MODULUS, seed_state
from tests.helpers.fmu_support import Slave, build, open_slave, run_slave

MACHINE = load_machine()
MODEL = plant_model(MACHINE)
TABLE = {v.name: v for v in MODEL.parameters}
COLUMNS = {name: i for i, name in enumerate(output_names(MACHINE.n))}
LAST_SEED = 2**31 - 2


def _set(slave: Slave, name: str, value: float) -> None:
    """Set a parameter through the FMI 2.0 setter of its type."""
    v = TABLE[name]
    vr = [[p.name for p in MODEL.variables].index(name)]
    if v.type == "Integer":
        slave.fmu.setInteger(vr, [int(value)])
    elif v.type == "Boolean":
        slave.fmu.setBoolean(vr, [bool(value)])
    else:
        slave.fmu.setReal(vr, [float(value)])


def _initializing(name: str) -> Slave:
    _, unzipped = build(MODEL)
    slave = open_slave(unzipped, name)
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    return slave


def _free(slave: Slave) -> None:
    """Free the instance (allowed in every state, so an earlier failure is not masked)."""
    slave.fmu.freeInstance()


def test_every_parameter_declares_a_finite_range_that_holds_its_default():
    """A Boolean's domain is its type; every other parameter has a finite min below a finite
    max, its default between them."""
    for v in MODEL.parameters:
        if v.type == "Boolean":
            continue
        assert v.min is not None and v.max is not None, v.name
        assert math.isfinite(v.min) and math.isfinite(v.max) and v.min < v.max, v.name
        assert v.min <= v.start <= v.max, v.name


def test_the_documented_domains_are_declared():
    """``seed`` an Integer 0 … 2³¹ − 2; ``soil_on`` and ``payload_on_link`` Booleans (1 or 0);
    ``payload_init`` from 0 to the largest declared bucket (1e3 m³) full of the densest
    declared soil (1e4 kg/m³); the initial angles within the joint limits' declared range."""
    seed = TABLE["seed"]
    assert (seed.type, seed.min, seed.max) == ("Integer", 0.0, float(LAST_SEED))
    assert TABLE["soil_on"].type == TABLE["payload_on_link"].type == "Boolean"
    assert (TABLE["bucket_capacity"].max, TABLE["soil_density"].max) == (1e3, 1e4)
    assert (TABLE["payload_init"].min, TABLE["payload_init"].max) == (0.0, 1e7)
    for j in range(2, MACHINE.n + 1):
        assert (TABLE[f"q_init[{j}]"].min, TABLE[f"q_init[{j}]"].max) == (-10.0, 10.0)


def test_every_shipped_scenario_lies_within_the_ranges():
    """The ranges are generous: no shipped scenario's plant settings are refused."""
    for name in scenario_names():
        for key, value in load_scenario(name).plant_overrides().items():
            v = TABLE[key]
            if v.type == "Boolean":
                assert value in (0.0, 1.0), (name, key)
            else:
                assert v.min <= value <= v.max, (name, key, value)


@pytest.mark.parametrize(("name", "value"), [
    ("payload_c[1]", 1e155), ("payload_c[2]", -1e200), ("q_init[2]", 1e300),
    ("q_init[4]", 1e17), ("dump_rate", 1e300), ("soil_ground_y", 1e300),
    ("soil_stiffness", 1e11), ("sigma_force", 1e300), ("force_bias_y", -1e300),
    ("payload_init", -1000.0), ("payload_init", 1.0000001e7), ("seed", -1),
    ("seed", LAST_SEED + 1),
])
def test_the_fmu_refuses_a_value_beyond_its_range_by_name(name, value):
    """fmi2Set<type> returns an error naming the parameter and its declared range, and the
    FMU still starts from its defaults."""
    slave = _initializing("plant-range")
    try:
        with pytest.raises(FMICallException):
            _set(slave, name, value)
        v = TABLE[name]
        assert f"'{name}'" in slave.last_error(), slave.last_error()
        assert f"outside its range [{v.min:.17g}, {v.max:.17g}]" in slave.last_error()
        slave.fmu.exitInitializationMode()
    finally:
        _free(slave)


@pytest.mark.parametrize("name", ["seed", "soil_on", "payload_on_link"])
def test_the_fmu_takes_seed_and_switches_only_by_their_type(name):
    """The modelDescription declares ``seed`` Integer in [0, 2³¹ − 2] and the switches Boolean,
    and fmi2SetReal (a fractional seed, a switch of 0.5) is refused by type."""
    _, unzipped = build(MODEL)
    declared = {v.name: v for v in read_model_description(str(unzipped)).modelVariables}
    kind = "Integer" if name == "seed" else "Boolean"
    assert declared[name].type == kind
    if name == "seed":
        assert (declared[name].min, declared[name].max) == ("0", str(LAST_SEED))
    slave = _initializing("plant-type")
    try:
        with pytest.raises(FMICallException):
            slave.fmu.setReal([[v.name for v in MODEL.variables].index(name)], [0.5])
        assert f"'{name}' (value reference" in slave.last_error()
        assert f"is of type {kind}, not Real" in slave.last_error()
        slave.fmu.exitInitializationMode()
    finally:
        _free(slave)


def _seed_state_by_hand(seed: int) -> int:
    """The generator's first state for a seed in integers (models/plant/sensors.py)."""
    prime, modulus = 67108859, 2**31 - 1
    a = seed % prime
    for _ in range(3):
        a = (a * a + 12345) % prime
    x = 1 + (31 * a + seed) % (modulus - 1)
    for _ in range(4):
        x = 48271 * x % modulus
    return x


def test_each_seed_of_the_range_starts_where_the_scramble_says():
    """The seed's first state is the scramble of the seed itself, so the range's two ends start
    different streams (2³¹ − 2 used to be folded onto 0 first, an alias of seed 0)."""
    seed = ca.SX.sym("seed")
    first = ca.Function("first", [seed], [seed_state(seed)])
    for value in (0, 1, 7, LAST_SEED - 1, LAST_SEED):
        assert float(first(value)) == _seed_state_by_hand(value), value
    assert _seed_state_by_hand(0) != _seed_state_by_hand(LAST_SEED)
    assert 0 < _seed_state_by_hand(LAST_SEED) < MODULUS


def _ends() -> list[tuple[str, float]]:
    """Every parameter at each end of its domain."""
    ends = []
    for v in MODEL.parameters:
        low, high = (0.0, 1.0) if v.type == "Boolean" else (v.min, v.max)
        ends += [(v.name, low), (v.name, high)]
    return ends


def test_at_each_end_of_each_range_every_output_stays_finite():
    """One parameter at a time at its min and at its max (a Boolean at 0 and 1), half a second
    of the valves opening at ±1 rad/s through the FMU: every output is finite on every step
    (models/README.md §6), and ``status`` has no bits but its two."""
    t = np.arange(100) * MODEL.step_size
    u = np.column_stack([np.sin(2 * np.pi * t), -np.cos(3 * t), np.sin(5 * t)])
    for name, value in _ends():
        slave = _initializing("plant-ends")
        try:
            _set(slave, name, value)
            slave.fmu.exitInitializationMode()
            y = run_slave(slave, MODEL, u)
        finally:
            _free(slave)
        assert np.isfinite(y).all(), (name, value)
        status = y[:, COLUMNS["status"]].astype(int)
        assert (status & ~(STATUS_INPUT_HELD | STATUS_STATE_HELD) == 0).all(), (name, value)
