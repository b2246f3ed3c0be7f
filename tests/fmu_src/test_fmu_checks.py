"""What the FMUs check (fmu_src/README.md, models/README.md §5), both FMI versions:

- ordered parameter pairs (``StepModel.ordered``): refused with both named at the end of
  initialization and when a tunable parameter is set, the same pairs as
  ``check_parameter_order`` refuses in Python;
- restored FMU states are checked like a set, not only checksummed: a blob whose checksum was
  recomputed over ``theta_max = -1``, an impossible mode, an unordered pair, a last step past a
  defined stop time or a non-finite output is refused, and a
  blob's ``c`` is evaluated again from its ``p``;
- ``SetDebugLogging(on, 0 categories)`` switches every category, ``logCalls`` too, and so does
  FMI 3.0's ``loggingOn`` at instantiation (FMI 2.0's leaves ``logCalls`` off);
- an input of magnitude 1e301 is out of range (status bit 2), not non-finite (bit 1);
- the set of live instances: hundreds of instances made and freed in random order, every live
  one accepted and every freed one refused at every moment.
"""

from __future__ import annotations

import ctypes
import dataclasses
import struct

import numpy as np
import pytest

from models.errors import UserError
from models.fmu.step_model import ParameterOrderError, check_parameter_order, order_violations
from models.seat.variables import STATUS_NONFINITE, STATUS_OUT_OF_RANGE
from tests.helpers.fmu_ctypes import Api
from tests.helpers.fmu_master import Master, grid_record
from tests.helpers.fmu_support import build
from tests.helpers.fmu_toy import toy_model
from tests.helpers.replay import platform_library

H = 0.005
SERIAL_HEADER = 80


@pytest.fixture(scope="module")
def seat():
    from models.fmu.registry import unit_model
    from models.machine import load_machine

    return unit_model("SalientSeat", load_machine())


@pytest.fixture(scope="module")
def seat_inputs(seat):
    from models.machine import load_machine

    return grid_record(seat, load_machine(), 0.5)


@pytest.fixture(scope="module")
def ordered_toy():
    """The toy unit with a tunable member in an ordered pair: the initial position ``y0``
    (fixed) must lie below the saturation threshold ``limit`` (tunable)."""
    return dataclasses.replace(toy_model("OrderedToy"), ordered=(("y0", "limit"),))


@pytest.fixture
def unit(seat, ordered_toy):
    """``unit(model, version, **options)``: a Master of the model's FMU, freed afterwards."""
    made: list[Master] = []

    def make(model, version: int, **options) -> Master:
        made.append(Master(model, build(model, version)[1], version, **options))
        return made[-1]

    yield make
    for m in made:
        m.close()


def enter_initialization(m: Master) -> None:
    if m.version == 2:
        m.fmu.setupExperiment(startTime=0.0)
        m.fmu.enterInitializationMode()
    else:
        m.fmu.enterInitializationMode(startTime=0.0)


# ---------------------------------------------------------------------------------------------
# Ordered parameter pairs

UNORDERED = {  # each value within its own range, the pair inverted
    ("bandstop_low_hz", "bandstop_high_hz"): (5.0, 4.0),
    ("cond_pass_hz", "cond_stop_hz"): (10.0, 9.0),
    ("identify_cond_pass_hz", "identify_cond_stop_hz"): (10.0, 9.0),
    ("identify_highpass_hz", "identify_lowpass_hz"): (3.0, 2.0),
    ("k_b_min", "k_b_max"): (2e8, 1e8),
    ("c_b_min", "c_b_max"): (2e6, 1e6),
    ("q_min[2]", "q_max[2]"): (0.5, 0.4),
}
#: The pairs that may be equal (bounds that fix a value).
MAY_BE_EQUAL = {("k_b_min", "k_b_max"), ("c_b_min", "c_b_max")}


def relation(pair: tuple[str, str]) -> str:
    return "at most" if pair in MAY_BE_EQUAL else "below"


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("pair", list(UNORDERED), ids=lambda p: p[0])
def test_an_unordered_pair_is_refused_at_the_end_of_initialization(unit, seat, seat_inputs,
                                                                   version, pair):
    low, high = pair
    m = unit(seat, version)
    enter_initialization(m)
    m.set_parameter(low, UNORDERED[pair][0])
    m.set_parameter(high, UNORDERED[pair][1])  # disorder is allowed while setting
    m.refused(m.fmu.exitInitializationMode, match=f"'{low}' = ")
    assert f"must be {relation(pair)} '{high}' = " in m.last_error()
    m.set_parameter(high, UNORDERED[pair][0] + 1.0)  # still in initialization: correct it
    m.fmu.exitInitializationMode()
    m.set_inputs(seat_inputs[0])
    m.do_step(0.0, H)


@pytest.mark.parametrize("version", [2, 3])
def test_a_tunable_set_that_breaks_a_pair_is_refused_and_stores_nothing(unit, ordered_toy,
                                                                        version):
    m = unit(ordered_toy, version)
    enter_initialization(m)
    m.fmu.exitInitializationMode()
    limit = m.vr["limit"]
    get = m.fmu.getReal if version == 2 else m.fmu.getFloat64
    m.refused(m.set_parameter, "limit", 0.05, match="'y0' = 0.10000000000000001 must be below")
    assert "'limit' = 0.050000000000000003" in m.last_error()
    assert get([limit]) == [0.5]
    m.set_parameter("limit", 0.2)
    assert get([limit]) == [0.2]
    m.do_step(0.0, H)


def test_python_checks_the_same_pairs(seat):
    assert seat.ordered == (("cond_pass_hz", "cond_stop_hz", False),
                            ("bandstop_low_hz", "bandstop_high_hz", False),
                            ("identify_cond_pass_hz", "identify_cond_stop_hz", False),
                            ("identify_highpass_hz", "identify_lowpass_hz", False),
                            ("k_b_min", "k_b_max", True), ("c_b_min", "c_b_max", True),
                            *((f"q_min[{k}]", f"q_max[{k}]", False) for k in range(1, 5)))
    check_parameter_order(seat, {})
    for (low, high), (a, b) in UNORDERED.items():
        with pytest.raises(ParameterOrderError) as info:
            check_parameter_order(seat, {low: a, high: b})
        assert isinstance(info.value, UserError)
        assert (f"'{low}' = {a:.17g} must be {relation((low, high))} '{high}' = {b:.17g}"
                in str(info.value))
        assert len(order_violations(seat, {low: a, high: b})) == 1
        assert order_violations(seat, {low: a, high: a + 1.0}) == []
    everything = {name: value for pair, values in UNORDERED.items()
                  for name, value in zip(pair, values, strict=True)}
    assert len(order_violations(seat, everything)) == len(UNORDERED)
    assert order_violations(seat, {"cond_stop_hz": 1.0}) != []  # equal is not below
    assert order_violations(seat, {"c_b_min": 1e6, "c_b_max": 1e6}) == []  # bounds may meet


def test_a_step_model_refuses_pairs_it_cannot_hold():
    toy = toy_model("Pairs")
    with pytest.raises(ValueError, match="numeric parameters"):
        dataclasses.replace(toy, ordered=(("y0", "nothing"),))
    with pytest.raises(ValueError, match="numeric parameters"):
        dataclasses.replace(toy, ordered=(("y0", "enabled"),))  # a Boolean
    with pytest.raises(ValueError, match="default parameters violate"):
        dataclasses.replace(toy, ordered=(("limit", "y0"),))


# ---------------------------------------------------------------------------------------------
# Restored states


def fnv1a(data: bytes) -> int:
    value = 0xcbf29ce484222325
    for byte in data:
        value = ((value ^ byte) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return value


def patched(blob: bytes, changes: dict[int, bytes]) -> bytes:
    """``blob`` with bytes replaced at offsets and its checksum recomputed (a forged blob)."""
    data = bytearray(blob)
    for offset, value in changes.items():
        data[offset: offset + len(value)] = value
    data[-8:] = struct.pack("<Q", fnv1a(bytes(data[:-8])))
    return bytes(data)


def parameter_offset(model, name: str) -> int:
    index = [v.name for v in model.parameters].index(name)
    return SERIAL_HEADER + 8 * (model.n_x + model.n_c + len(model.inputs) + index)


def output_offset(model, index: int) -> int:
    return SERIAL_HEADER + 8 * (model.n_x + model.n_c + len(model.inputs)
                                + len(model.parameters) + index)


def serialized(m: Master) -> bytes:
    state = m.fmu.getFMUstate() if m.version == 2 else m.fmu.getFMUState()
    if m.version == 2:
        blob = bytes(m.fmu.serializeFMUstate(state))
        m.fmu.freeFMUstate(state)
    else:
        blob = bytes(m.fmu.serializeFMUState(state))
        m.fmu.freeFMUState(state)
    return blob


def restore(m: Master, blob: bytes) -> None:
    if m.version == 2:
        state = m.fmu.deSerializeFMUstate(blob)
        m.fmu.setFMUstate(state)
        m.fmu.freeFMUstate(state)
    else:
        state = m.fmu.deserializeFMUState(blob)
        m.fmu.setFMUState(state)
        m.fmu.freeFMUState(state)


def run(m: Master, u: np.ndarray, first: int) -> np.ndarray:
    rows = []
    for k, row in enumerate(u, start=first):
        m.set_inputs(row)
        m.do_step(k * H, H)
        rows.append(m.outputs())
    return np.array(rows)


@pytest.mark.parametrize("version", [2, 3])
def test_a_forged_state_is_refused_and_the_instance_still_works(unit, seat, seat_inputs,
                                                                version):
    m = unit(seat, version)
    m.initialize()
    run(m, seat_inputs[:20], 0)
    blob = serialized(m)
    assert struct.unpack_from("<I", blob, 8)[0] == 3
    step_in_progress, step_canceled = 1 << 4, 1 << 6
    forged = {
        "'theta_max' = -1 is outside its range": {
            parameter_offset(seat, "theta_max"): struct.pack("<d", -1.0)},
        "'source_mode' = 0.5 is not a value of type": {
            parameter_offset(seat, "source_mode"): struct.pack("<d", 0.5)},
        "'bandstop_low_hz' = 5 must be below 'bandstop_high_hz' = 4": {
            parameter_offset(seat, "bandstop_low_hz"): struct.pack("<d", 5.0),
            parameter_offset(seat, "bandstop_high_hz"): struct.pack("<d", 4.0)},
        "(StepInProgress) is not one this FMU is ever in": {
            44: struct.pack("<I", step_in_progress)},
        "(StepCanceled) is not one this FMU is ever in": {44: struct.pack("<I", step_canceled)},
        "(several)": {44: struct.pack("<I", 0b1100)},
        # the FMU's own time a whole internal step past the last grid point it reached
        "inconsistent time": {48: struct.pack("<d", seat.step_size)},
        # a stop time defined at the start, 20 steps before the last step's end
        "inconsistent time: start 0 s, stop 0 s (defined: 1), end of the last step 0.1": {
            12: struct.pack("<I", struct.unpack_from("<I", blob, 12)[0] | 2),
            64: struct.pack("<d", 0.0)},
        # an output no step gives (the outputs are guarded finite)
        f"output '{seat.outputs[0].name}' = nan is not finite": {
            output_offset(seat, 0): struct.pack("<d", float("nan"))},
    }
    deserialize = m.fmu.deSerializeFMUstate if version == 2 else m.fmu.deserializeFMUState
    for message, changes in forged.items():
        m.refused(deserialize, patched(blob, changes), match=message)
    np.testing.assert_array_equal(run(m, seat_inputs[20:25], 20),
                                  seat.simulate(seat_inputs[:25])[20:])
    m.fmu.reset()
    m.initialize()
    np.testing.assert_array_equal(run(m, seat_inputs[:5], 0), seat.simulate(seat_inputs[:5]))


@pytest.mark.parametrize("version", [2, 3])
def test_a_restored_state_takes_its_c_from_its_parameters(unit, seat, seat_inputs, version):
    """c in the blob is garbage (checksum recomputed): the continuation is the genuine one."""
    m = unit(seat, version)
    m.initialize()
    run(m, seat_inputs[:30], 0)
    blob = serialized(m)
    c_at = SERIAL_HEADER + 8 * seat.n_x
    garbage = patched(blob, {c_at: struct.pack(f"<{seat.n_c}d", *([1e10] * seat.n_c))})
    genuine = run(m, seat_inputs[30:60], 30)
    restore(m, garbage)
    np.testing.assert_array_equal(run(m, seat_inputs[30:60], 30), genuine)
    np.testing.assert_array_equal(genuine, seat.simulate(seat_inputs[:60])[30:])


# ---------------------------------------------------------------------------------------------
# Logging, input ranges


@pytest.mark.parametrize("version", [2, 3])
def test_debug_logging_without_categories_switches_every_category(unit, version):
    toy = toy_model()
    m = unit(toy, version)
    m.initialize()
    m.fmu.setDebugLogging(True, [])
    m.do_step(0.0, H)
    assert any(f"fmi{version}DoStep(currentCommunicationPoint=0" in text
               for text in m.category_messages("logCalls")), m.category_messages("logCalls")
    m.fmu.setDebugLogging(False, [])
    before = len(m.category_messages("logCalls"))
    m.do_step(H, H)
    assert len(m.category_messages("logCalls")) == before


@pytest.mark.parametrize("version", [2, 3])
def test_logging_on_at_instantiation_switches_on_what_each_standard_says(unit, version):
    """FMI 3.0: "If loggingOn = fmi3True, then all <LogCategories> are enabled", so a step is
    logged under ``logCalls`` at once; FMI 2.0 leaves the choice to the FMU, whose loggingOn
    switches on every category but ``logCalls``. With loggingOn false neither logs a call."""
    toy = toy_model()
    on = unit(toy, version, logging_on=True)
    off = unit(toy, version, logging_on=False)
    for m in (on, off):
        m.initialize()
        m.do_step(0.0, H)
    logged = [text for text in on.category_messages("logCalls")
              if text.startswith(f"fmi{version}DoStep(currentCommunicationPoint=0")]
    assert len(logged) == (1 if version == 3 else 0)
    assert off.category_messages("logCalls") == []


@pytest.mark.parametrize("version", [2, 3])
def test_an_input_of_1e301_is_out_of_range_not_non_finite(unit, seat, seat_inputs, version):
    status_at = [v.name for v in seat.outputs].index("status")
    m = unit(seat, version)
    m.initialize()
    u = seat_inputs[:6].copy()
    u[2, 4] = 1e301  # F_x
    u[4, 4] = np.nan
    status = run(m, u, 0)[:, status_at].astype(int)
    assert status[2] & STATUS_OUT_OF_RANGE and not status[2] & STATUS_NONFINITE
    assert status[4] & STATUS_NONFINITE
    np.testing.assert_array_equal(status, seat.simulate(u)[:, status_at])


# ---------------------------------------------------------------------------------------------
# The set of live instances


@pytest.mark.parametrize("version", [2, 3])
def test_live_instances_stay_valid_through_many_creations_and_frees(version):
    """300 instances (the set grows from 64 slots to 1024) freed in random order: after every
    free, every live instance is accepted and every freed one refused (SetDebugLogging returns
    OK on a live instance and Error on anything else)."""
    toy = toy_model()
    fmu, unzipped = build(toy, version)
    from models.fmu.build import fmu_guid

    library = platform_library(unzipped, toy.identifier, version, windows=False)
    api = Api(version, ctypes.CDLL(str(library)), fmu_guid(fmu).encode(),
              {v.name: i for i, v in enumerate(toy.variables)})
    logging = api.fn(f"fmi{version}SetDebugLogging")
    live = [api.instantiate() for _ in range(300)]
    assert len({c.value for c in live}) == 300
    freed: list = []
    rng = np.random.default_rng(15)
    for index in rng.permutation(len(live)):
        c = live[index]
        api.call(f"fmi{version}FreeInstance", c)
        freed.append(c)
        live[index] = None
        still = [x for x in live if x is not None]
        sample = [still[i] for i in rng.choice(len(still), min(8, len(still)), replace=False)]
        assert all(logging(x, 0, ctypes.c_size_t(0), None) == 0 for x in sample)
        assert logging(freed[-1], 0, ctypes.c_size_t(0), None) == 3
        assert logging(freed[rng.integers(len(freed))], 0, ctypes.c_size_t(0), None) == 3
    assert all(logging(c, 0, ctypes.c_size_t(0), None) == 3 for c in freed)
    again = api.instantiate()  # the set was freed with the last instance: it starts over
    assert logging(again, 0, ctypes.c_size_t(0), None) == 0
    api.call(f"fmi{version}FreeInstance", again)
