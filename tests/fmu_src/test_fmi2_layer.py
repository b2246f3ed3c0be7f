"""The generic FMI 2.0 layer (fmu_src/) through fmpy's low-level FMU2Slave, on the toy unit:
instances, FMU states, reset, tunable parameters, value checks, illegal call sequences and
log filtering. Every rejected call must return an error, log why, and leave the process alive."""

from __future__ import annotations

import ctypes
import struct

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

from models.fmu.model_description import LOG_CATEGORIES
from tests.helpers.fmu_support import build, get_outputs, open_slave, run_slave, start, vrs
from tests.helpers.fmu_toy import toy_inputs, toy_model

H = 0.005


@pytest.fixture(scope="module")
def toy():
    return toy_model()


@pytest.fixture(scope="module")
def unzipped(toy, tmp_path_factory):
    return build(toy)[1]


@pytest.fixture(scope="module")
def other_unzipped(tmp_path_factory):
    """A second model (another identifier and GUID) for foreign FMU states."""
    return build(toy_model("OtherToy"))[1]


@pytest.fixture
def slave(unzipped):
    s = open_slave(unzipped)
    yield s
    s.fmu.freeInstance()


@pytest.fixture(scope="module")
def u():
    return toy_inputs(600, seed=3)


def VR(toy, name):
    return vrs(toy, [name])[0]


def assert_rejected(slave, call, *args, match: str):
    """``call`` fails with fmi2Error and the log's last error contains ``match``."""
    with pytest.raises(FMICallException) as info:
        call(*args)
    assert "status 3" in str(info.value)
    assert match in slave.last_error(), slave.log


# ---------------------------------------------------------------------------------------------
# Instances, states, reset


def test_two_instances_in_one_process_are_independent(toy, unzipped, u):
    a, b = open_slave(unzipped, "a"), open_slave(unzipped, "b")
    try:
        start(a)
        start(b, {VR(toy, "omega"): 20.0})
        ya, yb = [], []
        for k, row in enumerate(u):
            ya.append(run_slave(a, toy, row[None, :], first=k)[0])
            yb.append(run_slave(b, toy, (row * 0.5)[None, :], first=k)[0])
        p = toy.parameter_vector({"omega": 20.0})
        np.testing.assert_array_equal(np.array(ya), toy.simulate(u))
        np.testing.assert_array_equal(np.array(yb), toy.simulate(u * 0.5, p))
    finally:
        a.fmu.freeInstance()
        b.fmu.freeInstance()


def test_fmu_state_round_trip_reproduces_the_continuation(toy, slave, u):
    start(slave)
    run_slave(slave, toy, u[:200])
    state = slave.fmu.getFMUstate()
    first = run_slave(slave, toy, u[200:], first=200)
    slave.fmu.setFMUstate(state)
    again = run_slave(slave, toy, u[200:], first=200)
    np.testing.assert_array_equal(again, first)
    slave.fmu.freeFMUstate(state)
    np.testing.assert_array_equal(first, toy.simulate(u)[200:])


def test_serialized_state_restores_in_a_fresh_instance(toy, unzipped, slave, u):
    start(slave)
    run_slave(slave, toy, u[:300])
    state = slave.fmu.getFMUstate()
    blob = slave.fmu.serializeFMUstate(state)
    slave.fmu.freeFMUstate(state)
    assert bytes(blob[:8]) == b"CASFMUST"
    assert struct.unpack_from("<I", bytes(blob), 8)[0] == 3
    first = run_slave(slave, toy, u[300:], first=300)

    fresh = open_slave(unzipped, "fresh")
    try:
        restored = fresh.fmu.deSerializeFMUstate(blob)
        fresh.fmu.setFMUstate(restored)
        fresh.fmu.freeFMUstate(restored)
        np.testing.assert_array_equal(run_slave(fresh, toy, u[300:], first=300), first)
    finally:
        fresh.fmu.freeInstance()


def _corrupt(blob: bytes, offset: int, value: bytes) -> bytes:
    return blob[:offset] + value + blob[offset + len(value):]


def test_mismatched_serialized_states_are_rejected(toy, slave, unzipped, other_unzipped, u):
    start(slave)
    run_slave(slave, toy, u[:10])
    state = slave.fmu.getFMUstate()
    blob = bytes(slave.fmu.serializeFMUstate(state))
    slave.fmu.freeFMUstate(state)
    cases = {
        "no CASFMUST header": _corrupt(blob, 0, b"XXXXXXXX"),
        "layout version 9": _corrupt(blob, 8, struct.pack("<I", 9)),
        "another model": _corrupt(blob, 16, b"\0" * 8),
        "expected": blob[:-8],
        "checksum mismatch": _corrupt(blob, 100, bytes([blob[100] ^ 1])),
    }
    for message, bad in cases.items():
        assert_rejected(slave, slave.fmu.deSerializeFMUstate, bad, match=message)

    other = open_slave(other_unzipped, "other")
    try:
        start(other)
        foreign = other.fmu.getFMUstate()
        foreign_blob = other.fmu.serializeFMUstate(foreign)
        assert_rejected(slave, slave.fmu.deSerializeFMUstate, foreign_blob, match="another model")
        assert_rejected(slave, slave.fmu.setFMUstate, foreign,
                        match="not an FMU state of this model")
        other.fmu.freeFMUstate(foreign)
    finally:
        other.fmu.freeInstance()
    np.testing.assert_array_equal(run_slave(slave, toy, u[10:20], first=10),
                                  toy.simulate(u[:20])[10:])


def test_reset_restarts_like_a_fresh_instance(toy, slave, u):
    start(slave, {VR(toy, "omega"): 30.0})
    run_slave(slave, toy, u[:100])
    slave.fmu.terminate()
    slave.fmu.reset()
    start(slave)
    np.testing.assert_array_equal(run_slave(slave, toy, u), toy.simulate(u))


def test_a_long_communication_step_equals_single_steps(toy, unzipped, slave):
    other = open_slave(unzipped, "single")
    try:
        start(slave)
        start(other)
        force = VR(toy, "force")
        slave.fmu.setReal([force], [0.7])
        other.fmu.setReal([force], [0.7])
        slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=7 * H)
        for k in range(7):
            other.fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        np.testing.assert_array_equal(get_outputs(slave, toy), get_outputs(other, toy))
        assert slave.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(7 * H)
        assert slave.fmu.getBooleanStatus(fmi2Terminated) is False
    finally:
        other.fmu.freeInstance()


def test_tunable_parameter_in_step_mode_reevaluates_c_and_keeps_x(toy, slave, u):
    start(slave)
    run_slave(slave, toy, u[:50])
    slave.fmu.setReal([VR(toy, "gain")], [2.5])
    slave.fmu.setBoolean([VR(toy, "enabled")], [True])
    after = run_slave(slave, toy, u[50:100], first=50)

    p = toy.default_parameters()
    x, c = toy.init(p)
    for row in u[:50]:
        x, _ = toy.step(x, row, p, c)
    p2 = toy.parameter_vector({"gain": 2.5})
    _, c2 = toy.init(p2)
    expected = []
    for row in u[50:100]:
        x, y = toy.step(x, row, p2, c2)
        expected.append(np.asarray(y).ravel())
    np.testing.assert_array_equal(after, np.array(expected))
    assert slave.fmu.getReal([VR(toy, "gain")]) == [2.5]


def test_integer_and_boolean_variables(toy, slave):
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.fmu.setInteger([VR(toy, "mode")], [0])
    slave.fmu.setBoolean([VR(toy, "hold")], [True])
    slave.fmu.exitInitializationMode()
    assert slave.fmu.getInteger([VR(toy, "mode")]) == [0]
    assert slave.fmu.getBoolean([VR(toy, "hold")]) == [True]
    slave.fmu.setReal([VR(toy, "force")], [3.0])
    slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=2 * H)
    assert slave.fmu.getInteger([VR(toy, "count")]) == [1]  # count of step 2 (y_1) sees step 1
    assert slave.fmu.getReal([VR(toy, "selected")]) == slave.fmu.getReal([VR(toy, "pos")])
    assert slave.fmu.getReal([VR(toy, "pos")]) == [0.1]  # held
    assert slave.fmu.getBoolean([VR(toy, "saturated")]) == [False]


def test_outputs_in_initialization_mode_follow_the_inputs_set(toy, slave):
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    force, selected = VR(toy, "force"), VR(toy, "selected")
    slave.fmu.setReal([force], [1.0])
    with_one = slave.fmu.getReal([selected])[0]
    slave.fmu.setReal([force], [2.0])
    with_two = slave.fmu.getReal([selected])[0]
    slave.fmu.exitInitializationMode()
    expected = toy.simulate(np.array([[2.0, 0.0]]))[0]
    assert with_two == expected[2] and with_one != with_two
    np.testing.assert_array_equal(get_outputs(slave, toy), expected)


def test_start_time_offsets_the_communication_points(toy, slave):
    slave.fmu.setupExperiment(startTime=100.0)
    slave.fmu.enterInitializationMode()
    slave.fmu.exitInitializationMode()
    slave.fmu.doStep(currentCommunicationPoint=100.0, communicationStepSize=H)
    slave.fmu.doStep(currentCommunicationPoint=100.0 + H, communicationStepSize=H)
    assert_rejected(slave, slave.fmu.doStep, 100.0, H, match="currentCommunicationPoint")
    # two steps from t = 100 s are the model's first two steps: time only offsets the points
    held = np.array([[v.start or 0.0 for v in toy.inputs]] * 2)
    np.testing.assert_array_equal(get_outputs(slave, toy), toy.simulate(held)[-1])


# ---------------------------------------------------------------------------------------------
# Rejected calls


def test_do_step_before_initialization(toy, slave):
    assert_rejected(slave, slave.fmu.doStep, 0.0, H, match="illegal call sequence")
    assert "fmi2DoStep" in slave.last_error() and "Instantiated" in slave.last_error()


def test_set_fixed_parameter_after_initialization(toy, slave):
    start(slave)
    assert_rejected(slave, slave.fmu.setReal, [VR(toy, "omega")], [3.0],
             match="'omega' is a fixed parameter")
    assert_rejected(slave, slave.fmu.setInteger, [VR(toy, "mode")], [1], match="'mode' is a fixed")
    assert slave.fmu.getReal([VR(toy, "omega")]) == [toy.parameters[0].start]


def test_set_output(toy, slave):
    start(slave)
    assert_rejected(slave, slave.fmu.setReal, [VR(toy, "pos")], [1.0], match="'pos'")
    assert "is an output" in slave.last_error()


def test_bad_value_references_and_types(toy, slave):
    start(slave)
    assert_rejected(slave, slave.fmu.getReal, [999], match="unknown value reference 999")
    assert_rejected(slave, slave.fmu.setReal, [999], [1.0], match="unknown value reference 999")
    assert_rejected(slave, slave.fmu.getReal, [VR(toy, "count")], match="'count'")
    assert "of type Integer, not Real" in slave.last_error()
    assert_rejected(slave, slave.fmu.getInteger, [VR(toy, "pos")],
                    match="of type Real, not Integer")
    assert_rejected(slave, slave.fmu.getString, [0], match="no String variables")


def test_parameter_range_and_finiteness(toy, slave):
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    assert_rejected(slave, slave.fmu.setReal, [VR(toy, "omega")], [1000.0],
             match="'omega' = 1000 is outside its range [0.10000000000000001, 500]")
    assert_rejected(slave, slave.fmu.setReal, [VR(toy, "zeta")], [float("nan")], match="not finite")
    assert_rejected(slave, slave.fmu.setInteger, [VR(toy, "mode")], [3], match="'mode' = 3")
    # one bad value rejects the whole call: nothing was stored
    assert_rejected(slave, slave.fmu.setReal, [VR(toy, "zeta"), VR(toy, "omega")], [0.5, -1.0],
             match="'omega'")
    assert slave.fmu.getReal([VR(toy, "zeta")]) == [toy.parameters[1].start]
    slave.fmu.exitInitializationMode()
    assert_rejected(slave, slave.fmu.setReal, [VR(toy, "gain")], [1e6], match="'gain' = 1000000")


def test_inputs_take_any_value(toy, slave):
    """Inputs are not range-checked: the model's own safety stage handles bad values."""
    start(slave)
    slave.fmu.setReal([VR(toy, "force")], [float("nan")])
    slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    u = np.array([[float("nan") if v.name == "force" else (v.start or 0.0) for v in toy.inputs]])
    np.testing.assert_array_equal(get_outputs(slave, toy), toy.simulate(u)[-1])


def test_communication_steps_off_the_grid_run_the_grid_points_they_hold(toy, slave, u):
    """1.5 internal steps run one internal step, the next 0.5 the second (grid point 10 ms);
    invalid sizes are refused and change nothing."""
    start(slave)
    assert_rejected(slave, slave.fmu.doStep, 0.0, -H, match="must be finite and >= 0")
    assert_rejected(slave, slave.fmu.doStep, 0.0, float("nan"), match="must be finite")
    force = VR(toy, "force")
    slave.fmu.setReal([force], [float(u[0, 0])])
    slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.5 * H)
    reference = toy.simulate(u[[0, 0]])  # the second internal step still has u[0]: set at 0
    np.testing.assert_array_equal(get_outputs(slave, toy), reference[0])
    assert slave.fmu.getRealStatus(fmi2LastSuccessfulTime) == 1.5 * H
    slave.fmu.setReal([force], [float(u[1, 0])])  # set at 7.5 ms: not seen by grid point 10 ms
    slave.fmu.doStep(currentCommunicationPoint=1.5 * H, communicationStepSize=0.5 * H)
    np.testing.assert_array_equal(get_outputs(slave, toy), toy.simulate(u[[0, 1]])[1])
    slave.fmu.doStep(currentCommunicationPoint=2 * H, communicationStepSize=0.0)
    assert slave.fmu.getRealStatus(fmi2LastSuccessfulTime) == 2 * H


def test_wrong_communication_point(toy, slave):
    start(slave)
    slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    assert_rejected(slave, slave.fmu.doStep, 0.0, H, match="currentCommunicationPoint = 0 s")
    assert_rejected(slave, slave.fmu.doStep, 2 * H, H, match="but the FMU is at 0.005")
    slave.fmu.doStep(currentCommunicationPoint=H * (1 + 1e-12), communicationStepSize=H)


def test_double_terminate_and_calls_after_terminate(toy, slave):
    start(slave)
    slave.fmu.terminate()
    assert_rejected(slave, slave.fmu.terminate, match="illegal call sequence")
    assert_rejected(slave, slave.fmu.doStep, 0.0, H, match="Terminated mode")
    assert_rejected(slave, slave.fmu.setReal, [VR(toy, "force")], [1.0],
                    match="illegal call sequence")
    assert len(slave.fmu.getReal([VR(toy, "pos")])) == 1


def test_double_free_and_calls_on_a_freed_instance(unzipped):
    s = open_slave(unzipped)
    fmu = s.fmu
    component = ctypes.c_void_p(fmu.component)
    fmu.fmi2FreeInstance(component)
    fmu.fmi2FreeInstance(component)  # ignored: the pointer is no live instance
    assert fmu.dll.fmi2DoStep(component, ctypes.c_double(0.0), ctypes.c_double(H), 1) == 3
    assert fmu.dll.fmi2Terminate(component) == 3
    assert fmu.dll.fmi2DoStep(None, ctypes.c_double(0.0), ctypes.c_double(H), 1) == 3
    fmu.freeLibrary()


def test_state_calls_with_bad_pointers(toy, slave):
    start(slave)
    assert_rejected(slave, slave.fmu.setFMUstate, None, match="the FMU state is NULL")
    bogus = ctypes.create_string_buffer(64)
    assert_rejected(slave, slave.fmu.setFMUstate, ctypes.cast(bogus, ctypes.c_void_p),
             match="not an FMU state of this model")
    state = slave.fmu.getFMUstate()
    slave.fmu.freeFMUstate(state)
    slave.fmu.freeFMUstate(ctypes.c_void_p())  # NULL: nothing to free


def test_initialization_sequence_errors(toy, slave):
    assert_rejected(slave, slave.fmu.exitInitializationMode, match="illegal call sequence")
    assert_rejected(slave, slave.fmu.getReal, [VR(toy, "pos")], match="illegal call sequence")
    slave.fmu.enterInitializationMode()
    assert_rejected(slave, slave.fmu.setupExperiment, None, 0.0, None,
                    match="illegal call sequence")
    assert_rejected(slave, slave.fmu.enterInitializationMode, match="InitializationMode mode")


def test_unsupported_functions_return_errors(toy, slave):
    start(slave)
    dll, c = slave.fmu.dll, ctypes.c_void_p(slave.fmu.component)
    assert dll.fmi2GetDerivatives(c, None, ctypes.c_size_t(0)) == 3
    assert "model exchange (fmi2GetDerivatives)" in slave.last_error()
    assert dll.fmi2EnterEventMode(c) == 3
    assert dll.fmi2SetTime(c, ctypes.c_double(0.0)) == 3
    assert dll.fmi2CancelStep(c) == 3
    assert dll.fmi2GetDirectionalDerivative(c, None, 0, None, 0, None, None) == 3
    assert "directional derivatives" in slave.last_error()
    assert dll.fmi2SetRealInputDerivatives(c, None, 0, None, None) == 3
    np.testing.assert_array_equal(get_outputs(slave, toy), toy.simulate(np.zeros((1, 2)))[0])


def test_instantiation_is_refused_for_wrong_guid_or_type(unzipped):
    with pytest.raises(Exception, match="Failed to instantiate"):
        open_slave(unzipped, guid="{00000000-0000-0000-0000-000000000000}")
    s = open_slave(unzipped)
    try:
        fmi2_model_exchange = 0
        cb = s.fmu.callbacks
        instantiate = s.fmu.dll.fmi2Instantiate
        instantiate.restype = ctypes.c_void_p
        assert not instantiate(b"me", fmi2_model_exchange, s.fmu.guid.encode(), b"",
                               ctypes.byref(cb), 0, 0)
        assert "co-simulation only" in s.last_error()
        assert not instantiate(b"cs", 1, b"{wrong}", b"", ctypes.byref(cb), 0, 0)
        assert "fmi2Instantiate: GUID {wrong} does not match" in s.last_error()
    finally:
        s.fmu.freeInstance()


# ---------------------------------------------------------------------------------------------
# Logging


def test_logging_categories_filter(toy, unzipped):
    quiet = open_slave(unzipped, logging_on=False)
    try:
        start(quiet)
        assert quiet.messages("logCalls") == []
        with pytest.raises(FMICallException):
            quiet.fmu.getReal([999])
        assert quiet.messages("logStatusError")  # errors pass even with logging off
        quiet.fmu.setDebugLogging(True, ["logCalls"])
        quiet.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
        assert any("fmi2DoStep(currentCommunicationPoint=0" in m
                   for m in quiet.messages("logCalls"))
        quiet.fmu.setDebugLogging(False, [])  # everything off, errors too
        before = len(quiet.log)
        with pytest.raises(FMICallException):
            quiet.fmu.getReal([999])
        assert len(quiet.log) == before
        quiet.fmu.setDebugLogging(True, ["logStatusError"])
        with pytest.raises(FMICallException):
            quiet.fmu.setDebugLogging(True, ["logNoSuchThing"])
        assert "unknown log category 'logNoSuchThing'" in quiet.last_error()
        quiet.fmu.setDebugLogging(True, [c.name for c in LOG_CATEGORIES])
    finally:
        quiet.fmu.freeInstance()

    verbose = open_slave(unzipped, logging_on=True)
    try:
        start(verbose)
        assert verbose.messages("logCalls") == []  # logCalls only when named
        verbose.fmu.setDebugLogging(True, ["logAll"])
        verbose.fmu.getReal([0])
        assert verbose.messages("logCalls") == ["fmi2GetReal(nvr=1)"]
    finally:
        verbose.fmu.freeInstance()
