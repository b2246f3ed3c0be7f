"""Misuse: every fmi2 and every fmi3 entry point, called from every state of the
respective co-simulation state machine, through our own ctypes bindings (no fmpy wrapper between:
it raises on an error status). The cases are generated from one transcription per standard of
its table of allowed calls, below:

- allowed calls succeed, or fail only for a reason of ours that the FMU documents
  (``REFUSED``: a capability the modelDescription declares absent);
- disallowed calls return Error, log "illegal call sequence" with the function's name, and leave
  the instance exactly as it was (its serialized FMU state is byte-identical);
- allowed calls that change the state lead where the standard's state machine says;
- nothing crashes, and afterwards the instance still works: reset, initialize and 20 steps give
  the Python reference bit for bit.

The toy unit is built with a step function that fails on one input value, the real way into
the Error state. States this FMU can never be in are listed with the reason (``UNREACHABLE``),
and a test checks that every state of each table is either driven or listed.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from tests.helpers.fmu_ctypes import FAIL_AT, VOID, Api, D, H, Z
from tests.helpers.fmu_support import build
from tests.helpers.fmu_toy import toy_inputs, toy_model
from tests.helpers.replay import platform_library

# ---------------------------------------------------------------------------------------------
# FMI 2.0: the table of section 4.2.4 of the FMI 2.0.4 standard ("State Machine of Calling
# Sequence from Master to Slave"), co-simulation columns. Model-exchange functions have no row
# in it: on a co-simulation instance they are allowed in no state.

FMI2_STATES = ("StartAndEnd", "Instantiated", "InitializationMode", "StepComplete",
               "StepInProgress", "StepFailed", "StepCanceled", "Terminated", "Error", "Fatal")
_ALL2 = set(FMI2_STATES)
_INSTANCE2 = {"Instantiated", "InitializationMode", "StepComplete", "StepFailed", "StepCanceled",
              "Terminated", "Error"}
_GETTABLE2 = _INSTANCE2 - {"Instantiated"}
_SETTABLE2 = {"Instantiated", "InitializationMode", "StepComplete"}
_STATUS2 = {"StepComplete", "StepInProgress", "StepFailed", "Terminated"}

FMI2_TABLE: dict[str, set[str]] = {
    "fmi2GetTypesPlatform": _ALL2,
    "fmi2GetVersion": _ALL2,
    "fmi2SetDebugLogging": _INSTANCE2 | {"StepInProgress"},
    "fmi2Instantiate": {"StartAndEnd"},
    "fmi2FreeInstance": _INSTANCE2,
    "fmi2SetupExperiment": {"Instantiated"},
    "fmi2EnterInitializationMode": {"Instantiated"},
    "fmi2ExitInitializationMode": {"InitializationMode"},
    "fmi2Terminate": {"StepComplete", "StepFailed"},
    "fmi2Reset": _INSTANCE2,
    "fmi2GetReal": _GETTABLE2,
    "fmi2GetInteger": _GETTABLE2,
    "fmi2GetBoolean": _GETTABLE2,
    "fmi2GetString": _GETTABLE2,
    "fmi2SetReal": _SETTABLE2,
    "fmi2SetInteger": _SETTABLE2,
    "fmi2SetBoolean": _SETTABLE2,
    "fmi2SetString": _SETTABLE2,
    "fmi2GetFMUstate": _INSTANCE2,
    "fmi2SetFMUstate": _INSTANCE2,
    "fmi2FreeFMUstate": _INSTANCE2,
    "fmi2SerializedFMUstateSize": _INSTANCE2,
    "fmi2SerializeFMUstate": _INSTANCE2,
    "fmi2DeSerializeFMUstate": _INSTANCE2,
    "fmi2GetDirectionalDerivative": _GETTABLE2,
    "fmi2SetRealInputDerivatives": _SETTABLE2,
    "fmi2GetRealOutputDerivatives": {"StepComplete", "StepFailed", "StepCanceled", "Terminated",
                                     "Error"},
    "fmi2DoStep": {"StepComplete"},
    "fmi2CancelStep": {"StepInProgress"},
    "fmi2GetStatus": _STATUS2,
    "fmi2GetRealStatus": _STATUS2,
    "fmi2GetIntegerStatus": _STATUS2,
    "fmi2GetBooleanStatus": _STATUS2,
    "fmi2GetStringStatus": _STATUS2,
    **{name: set() for name in (
        "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
        "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates",
        "fmi2GetDerivatives", "fmi2GetEventIndicators", "fmi2GetContinuousStates",
        "fmi2GetNominalsOfContinuousStates")},
}

#: Where the allowed state-changing calls lead (the state machine's transitions).
FMI2_NEXT = {"fmi2EnterInitializationMode": "InitializationMode",
             "fmi2ExitInitializationMode": "StepComplete", "fmi2Terminate": "Terminated",
             "fmi2Reset": "Instantiated", "fmi2FreeInstance": "StartAndEnd"}

# ---------------------------------------------------------------------------------------------
# FMI 3.0: the co-simulation state machine of section 4.2 of the FMI 3.0.1 standard with the
# common states of section 2.3 ("Allowed Function Calls" of each state), for an instance made as
# this FMU must be (hasEventMode=false so eventModeUsed=false; no structural parameters, clocks
# or intermediate update). Calls the standard allows only under those absent conditions are
# allowed nowhere here: fmi3EnterEventMode, fmi3EnterStepMode, fmi3EnterConfigurationMode,
# fmi3ExitConfigurationMode, the clock and discrete-state functions. Model-exchange and
# scheduled-execution functions are not part of the co-simulation state machine.

FMI3_STATES = ("StartAndEnd", "Instantiated", "ConfigurationMode", "InitializationMode",
               "EventMode", "StepMode", "IntermediateUpdateMode", "ReconfigurationMode",
               "StepDiscarded", "Terminated", "Error", "Fatal")
_ANY3 = set(FMI3_STATES) - {"StartAndEnd", "Fatal"}
_SETABLE3 = {"Instantiated", "InitializationMode", "EventMode", "StepMode", "StepDiscarded",
             "Terminated", "Error"}
_GET3 = {"InitializationMode", "EventMode", "StepMode", "IntermediateUpdateMode",
         "StepDiscarded", "Terminated", "Error"}
_SET3 = {"Instantiated", "ConfigurationMode", "InitializationMode", "EventMode", "StepMode",
         "IntermediateUpdateMode", "ReconfigurationMode"}
_DERIVATIVES3 = {"InitializationMode", "EventMode", "StepMode", "StepDiscarded", "Terminated"}
_TYPES3 = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
           "UInt64", "Boolean", "String", "Binary")

FMI3_TABLE: dict[str, set[str]] = {
    "fmi3GetVersion": set(FMI3_STATES),
    "fmi3SetDebugLogging": _ANY3,
    "fmi3InstantiateCoSimulation": {"StartAndEnd"},
    "fmi3InstantiateModelExchange": set(),
    "fmi3InstantiateScheduledExecution": set(),
    "fmi3FreeInstance": _ANY3 | {"Fatal"},
    "fmi3EnterInitializationMode": {"Instantiated"},
    "fmi3ExitInitializationMode": {"InitializationMode"},
    "fmi3EnterEventMode": set(),
    "fmi3Terminate": {"EventMode", "StepMode", "StepDiscarded"},
    "fmi3Reset": _ANY3 - {"IntermediateUpdateMode"},
    **{f"fmi3Get{t}": _GET3 for t in _TYPES3},
    **{f"fmi3Set{t}": _SET3 for t in _TYPES3},
    "fmi3GetClock": set(),
    "fmi3SetClock": set(),
    "fmi3GetNumberOfVariableDependencies": _GET3 - {"IntermediateUpdateMode"},
    "fmi3GetVariableDependencies": _GET3 - {"IntermediateUpdateMode"},
    "fmi3GetFMUState": _SETABLE3,
    "fmi3SetFMUState": _SETABLE3,
    "fmi3FreeFMUState": _SETABLE3,
    "fmi3SerializedFMUStateSize": _SETABLE3,
    "fmi3SerializeFMUState": _SETABLE3,
    "fmi3DeserializeFMUState": _SETABLE3,
    "fmi3GetDirectionalDerivative": _DERIVATIVES3,
    "fmi3GetAdjointDerivative": _DERIVATIVES3,
    "fmi3EnterConfigurationMode": set(),
    "fmi3ExitConfigurationMode": set(),
    **{name: set() for name in (
        "fmi3GetIntervalDecimal", "fmi3GetIntervalFraction", "fmi3GetShiftDecimal",
        "fmi3GetShiftFraction", "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction",
        "fmi3SetShiftDecimal", "fmi3SetShiftFraction", "fmi3EvaluateDiscreteStates",
        "fmi3UpdateDiscreteStates", "fmi3EnterStepMode")},
    "fmi3GetOutputDerivatives": {"StepMode", "StepDiscarded", "Terminated", "Error"},
    "fmi3DoStep": {"StepMode"},
    **{name: set() for name in (
        "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep", "fmi3SetTime",
        "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives",
        "fmi3GetEventIndicators", "fmi3GetContinuousStates",
        "fmi3GetNominalsOfContinuousStates", "fmi3GetNumberOfEventIndicators",
        "fmi3GetNumberOfContinuousStates", "fmi3ActivateModelPartition")},
}

FMI3_NEXT = {"fmi3EnterInitializationMode": "InitializationMode",
             "fmi3ExitInitializationMode": "StepMode", "fmi3Terminate": "Terminated",
             "fmi3Reset": "Instantiated", "fmi3FreeInstance": "StartAndEnd"}

# ---------------------------------------------------------------------------------------------
# What this FMU does differently, and documents (modelDescription capability flags, fmu_src/
# README): calls the standard allows that it refuses, with the log message's key words.

REFUSED = {
    "fmi2GetDirectionalDerivative": "providesDirectionalDerivative=false",
    "fmi2SetRealInputDerivatives": "canInterpolateInputs=false",
    "fmi2GetRealOutputDerivatives": "maxOutputDerivativeOrder=0",
    "fmi2GetStatus": "steps are never pending",
    "fmi2GetIntegerStatus": "is not an Integer status",
    "fmi2GetStringStatus": "steps are never pending",
    "fmi3GetNumberOfVariableDependencies": "providesPerElementDependencies=false",
    "fmi3GetVariableDependencies": "providesPerElementDependencies=false",
    "fmi3GetDirectionalDerivative": "providesDirectionalDerivatives=false",
    "fmi3GetAdjointDerivative": "providesAdjointDerivatives=false",
    "fmi3GetOutputDerivatives": "maxOutputDerivativeOrder=0",
}

#: Functions without an instance argument: their table row is about the process, so they are
#: called once, from StartAndEnd (and the instantiation refusals are checked there too).
INSTANCE_FREE = {"fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate", "fmi3GetVersion",
                 "fmi3InstantiateCoSimulation", "fmi3InstantiateModelExchange",
                 "fmi3InstantiateScheduledExecution"}

UNREACHABLE = {
    "StepInProgress": "doStep is synchronous and never returns Pending",
    "StepFailed": "doStep never returns Discard (a rejected step size is an Error that keeps "
                  "the state)",
    "StepCanceled": "fmi2CancelStep is never allowed (no step is ever in progress)",
    "StepDiscarded": "fmi3DoStep never returns Discard",
    "Fatal": "no failure of this FMU affects other instances: the worst is Error",
    "EventMode": "hasEventMode=false: instantiation with eventModeUsed=true is refused",
    "ConfigurationMode": "no structural parameters",
    "ReconfigurationMode": "no structural parameters",
    "IntermediateUpdateMode": "providesIntermediateUpdate=false: the FMU never calls back",
}

#: The core's mode bits (fmu_src/fmu_core.h), read from offset 44 of a serialized state.
MODE_BITS = {"Instantiated": 1, "InitializationMode": 2, "StepComplete": 3, "StepMode": 3,
             "Terminated": 7, "Error": 8}


# ---------------------------------------------------------------------------------------------
# Driving the C API


def works_like_new(api: Api, c: VOID, reference: np.ndarray, u: np.ndarray) -> None:
    """Reset, initialize and 20 steps reproduce the Python reference bit for bit."""
    assert api.call(f"{api.prefix()}Reset", c) == 0
    api.to_step(c)
    for k, row in enumerate(u):
        assert api.set_force(c, float(row[0])) == 0
        assert api.do_step(c, k * H) == 0
        assert api.outputs(c) == [reference[k, 0], reference[k, 2]]


# ---------------------------------------------------------------------------------------------
# Arguments: a valid call of each function (what an allowed call gets), as ctypes objects.


@dataclass
class Ctx:
    api: Api
    c: VOID
    t: float = 0.0
    states: list = field(default_factory=list)  # FMU states to free after the call

    def array(self, ctype, *values):
        return (ctype * max(1, len(values)))(*values)

    def vr(self, *names: str):
        return self.array(ctypes.c_uint32, *(self.api.vr[n] for n in names))

    def new_state(self) -> VOID:
        state = VOID()
        name = "fmi2GetFMUstate" if self.api.version == 2 else "fmi3GetFMUState"
        if self.api.call(name, self.c, ctypes.byref(state)) == 0:
            self.states.append(state)
        return state

    def blob(self):
        """A serialized state of the instance (8 stray bytes when there is no live instance)."""
        try:
            data = self.api.serialized(self.c)
            return ctypes.create_string_buffer(data, len(data))
        except AssertionError:
            return ctypes.create_string_buffer(8)

    def out_state(self) -> VOID:
        state = VOID()
        self.states.append(state)
        return state


def _fmi2_args(k: Ctx) -> dict[str, Callable[[], tuple]]:
    c, i32, dbl = k.c, ctypes.c_int, D
    size = Z(0)
    return {
        "fmi2SetDebugLogging": lambda: (c, 1, Z(0), None),
        "fmi2FreeInstance": lambda: (c,),
        "fmi2SetupExperiment": lambda: (c, 0, D(0.0), D(0.0), 0, D(0.0)),
        "fmi2EnterInitializationMode": lambda: (c,),
        "fmi2ExitInitializationMode": lambda: (c,),
        "fmi2Terminate": lambda: (c,),
        "fmi2Reset": lambda: (c,),
        "fmi2GetReal": lambda: (c, k.vr("pos"), Z(1), k.array(dbl)),
        "fmi2GetInteger": lambda: (c, k.vr("count"), Z(1), k.array(i32)),
        "fmi2GetBoolean": lambda: (c, k.vr("saturated"), Z(1), k.array(i32)),
        "fmi2GetString": lambda: (c, k.vr(), Z(0), k.array(ctypes.c_char_p)),
        "fmi2SetReal": lambda: (c, k.vr("force"), Z(1), k.array(dbl, 0.25)),
        "fmi2SetInteger": lambda: (c, k.vr(), Z(0), k.array(i32)),
        "fmi2SetBoolean": lambda: (c, k.vr("hold"), Z(1), k.array(i32, 0)),
        "fmi2SetString": lambda: (c, k.vr(), Z(0), k.array(ctypes.c_char_p)),
        "fmi2GetFMUstate": lambda: (c, ctypes.byref(k.out_state())),
        "fmi2SetFMUstate": lambda: (c, k.new_state()),
        "fmi2FreeFMUstate": lambda: (c, ctypes.byref(k.new_state())),
        "fmi2SerializedFMUstateSize": lambda: (c, k.new_state(), ctypes.byref(size)),
        "fmi2SerializeFMUstate": lambda: (c, k.new_state(), ctypes.create_string_buffer(4096),
                                          Z(4096)),
        "fmi2DeSerializeFMUstate": lambda: (c, (b := k.blob()), Z(len(b.raw)),
                                            ctypes.byref(k.out_state())),
        "fmi2GetDirectionalDerivative": lambda: (c, k.vr("pos"), Z(1), k.vr("force"), Z(1),
                                                 k.array(dbl, 1.0), k.array(dbl)),
        "fmi2EnterEventMode": lambda: (c,),
        "fmi2NewDiscreteStates": lambda: (c, ctypes.create_string_buffer(64)),
        "fmi2EnterContinuousTimeMode": lambda: (c,),
        "fmi2CompletedIntegratorStep": lambda: (c, 1, k.array(i32), k.array(i32)),
        "fmi2SetTime": lambda: (c, D(0.0)),
        "fmi2SetContinuousStates": lambda: (c, k.array(dbl), Z(0)),
        "fmi2GetDerivatives": lambda: (c, k.array(dbl), Z(0)),
        "fmi2GetEventIndicators": lambda: (c, k.array(dbl), Z(0)),
        "fmi2GetContinuousStates": lambda: (c, k.array(dbl), Z(0)),
        "fmi2GetNominalsOfContinuousStates": lambda: (c, k.array(dbl), Z(0)),
        "fmi2SetRealInputDerivatives": lambda: (c, k.vr("force"), Z(1), k.array(i32, 1),
                                                k.array(dbl, 0.0)),
        "fmi2GetRealOutputDerivatives": lambda: (c, k.vr("pos"), Z(1), k.array(i32, 1),
                                                 k.array(dbl)),
        "fmi2DoStep": lambda: (c, D(k.t), D(H), 1),
        "fmi2CancelStep": lambda: (c,),
        "fmi2GetStatus": lambda: (c, 0, k.array(i32)),
        "fmi2GetRealStatus": lambda: (c, 2, k.array(dbl)),
        "fmi2GetIntegerStatus": lambda: (c, 0, k.array(i32)),
        "fmi2GetBooleanStatus": lambda: (c, 3, k.array(i32)),
        "fmi2GetStringStatus": lambda: (c, 1, k.array(ctypes.c_char_p)),
    }


_NUMERIC3 = {"Float32": ctypes.c_float, "Float64": D, "Int8": ctypes.c_int8,
             "UInt8": ctypes.c_uint8, "Int16": ctypes.c_int16, "UInt16": ctypes.c_uint16,
             "Int32": ctypes.c_int32, "UInt32": ctypes.c_uint32, "Int64": ctypes.c_int64,
             "UInt64": ctypes.c_uint64, "Boolean": ctypes.c_bool, "String": ctypes.c_char_p}
#: The variable each typed get/set reaches (none of the other types exist: an empty call).
_VARIABLE3 = {"GetFloat64": ("pos", 0.0), "GetInt32": ("count", 0),
              "GetBoolean": ("saturated", False), "SetFloat64": ("force", 0.25),
              "SetBoolean": ("hold", False)}


def _typed3(k: Ctx, name: str) -> tuple:
    action, kind = name[4:7], name[7:]
    if kind == "Binary":
        sizes = k.array(Z)
        if action == "Get":
            return (k.c, k.vr(), Z(0), sizes, k.array(VOID), Z(0))
        return (k.c, k.vr(), Z(0), sizes, k.array(VOID), Z(0))
    target = _VARIABLE3.get(action + kind)
    if target is None:
        return (k.c, k.vr(), Z(0), k.array(_NUMERIC3[kind]), Z(0))
    return (k.c, k.vr(target[0]), Z(1), k.array(_NUMERIC3[kind], target[1]), Z(1))


def _fmi3_args(k: Ctx) -> dict[str, Callable[[], tuple]]:
    c, dbl, u64, flag = k.c, D, ctypes.c_uint64, ctypes.c_bool
    size = Z(0)
    args = {
        "fmi3SetDebugLogging": lambda: (c, True, Z(0), None),
        "fmi3FreeInstance": lambda: (c,),
        "fmi3EnterInitializationMode": lambda: (c, False, D(0.0), D(0.0), False, D(0.0)),
        "fmi3ExitInitializationMode": lambda: (c,),
        "fmi3EnterEventMode": lambda: (c,),
        "fmi3Terminate": lambda: (c,),
        "fmi3Reset": lambda: (c,),
        "fmi3GetClock": lambda: (c, k.vr(), Z(0), k.array(flag)),
        "fmi3SetClock": lambda: (c, k.vr(), Z(0), k.array(flag)),
        "fmi3GetNumberOfVariableDependencies": lambda: (c, k.api.vr["pos"], ctypes.byref(size)),
        "fmi3GetVariableDependencies": lambda: (c, k.api.vr["pos"], k.array(Z), k.vr(),
                                                k.array(Z), k.array(ctypes.c_int), Z(0)),
        "fmi3GetFMUState": lambda: (c, ctypes.byref(k.out_state())),
        "fmi3SetFMUState": lambda: (c, k.new_state()),
        "fmi3FreeFMUState": lambda: (c, ctypes.byref(k.new_state())),
        "fmi3SerializedFMUStateSize": lambda: (c, k.new_state(), ctypes.byref(size)),
        "fmi3SerializeFMUState": lambda: (c, k.new_state(), ctypes.create_string_buffer(4096),
                                          Z(4096)),
        "fmi3DeserializeFMUState": lambda: (c, (b := k.blob()), Z(len(b.raw)),
                                            ctypes.byref(k.out_state())),
        "fmi3EnterConfigurationMode": lambda: (c,),
        "fmi3ExitConfigurationMode": lambda: (c,),
        "fmi3GetIntervalDecimal": lambda: (c, k.vr(), Z(0), k.array(dbl), k.array(ctypes.c_int)),
        "fmi3GetIntervalFraction": lambda: (c, k.vr(), Z(0), k.array(u64), k.array(u64),
                                            k.array(ctypes.c_int)),
        "fmi3GetShiftDecimal": lambda: (c, k.vr(), Z(0), k.array(dbl)),
        "fmi3GetShiftFraction": lambda: (c, k.vr(), Z(0), k.array(u64), k.array(u64)),
        "fmi3SetIntervalDecimal": lambda: (c, k.vr(), Z(0), k.array(dbl)),
        "fmi3SetIntervalFraction": lambda: (c, k.vr(), Z(0), k.array(u64), k.array(u64)),
        "fmi3SetShiftDecimal": lambda: (c, k.vr(), Z(0), k.array(dbl)),
        "fmi3SetShiftFraction": lambda: (c, k.vr(), Z(0), k.array(u64), k.array(u64)),
        "fmi3EvaluateDiscreteStates": lambda: (c,),
        "fmi3UpdateDiscreteStates": lambda: (c, *(ctypes.byref(flag()) for _ in range(5)),
                                             ctypes.byref(D())),
        "fmi3EnterContinuousTimeMode": lambda: (c,),
        "fmi3CompletedIntegratorStep": lambda: (c, True, ctypes.byref(flag()),
                                                ctypes.byref(flag())),
        "fmi3SetTime": lambda: (c, D(0.0)),
        "fmi3SetContinuousStates": lambda: (c, k.array(dbl), Z(0)),
        "fmi3GetContinuousStateDerivatives": lambda: (c, k.array(dbl), Z(0)),
        "fmi3GetEventIndicators": lambda: (c, k.array(dbl), Z(0)),
        "fmi3GetContinuousStates": lambda: (c, k.array(dbl), Z(0)),
        "fmi3GetNominalsOfContinuousStates": lambda: (c, k.array(dbl), Z(0)),
        "fmi3GetNumberOfEventIndicators": lambda: (c, ctypes.byref(size)),
        "fmi3GetNumberOfContinuousStates": lambda: (c, ctypes.byref(size)),
        "fmi3EnterStepMode": lambda: (c,),
        "fmi3GetOutputDerivatives": lambda: (c, k.vr("pos"), Z(1), k.array(ctypes.c_int32, 1),
                                             k.array(dbl), Z(1)),
        "fmi3DoStep": lambda: (c, D(k.t), D(H), True, *(ctypes.byref(flag()) for _ in range(3)),
                               ctypes.byref(D())),
        "fmi3ActivateModelPartition": lambda: (c, 0, D(0.0)),
    }
    for derivative in ("fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative"):
        args[derivative] = lambda: (c, k.vr("pos"), Z(1), k.vr("force"), Z(1), k.array(dbl, 1.0),
                                    Z(1), k.array(dbl), Z(1))
    for name in FMI3_TABLE:
        if name[4:7] in ("Get", "Set") and name[7:] in _TYPES3:
            args[name] = (lambda n: lambda: _typed3(k, n))(name)
    return args


TABLES = {2: (FMI2_STATES, FMI2_TABLE, FMI2_NEXT), 3: (FMI3_STATES, FMI3_TABLE, FMI3_NEXT)}
RECIPES = {"Instantiated": None, "InitializationMode": "to_initialization",
           "StepComplete": "to_step", "StepMode": "to_step", "Terminated": "to_terminated",
           "Error": "to_error"}


def _cases() -> list[tuple[int, str, str]]:
    cases = []
    for version, (states, table, _) in TABLES.items():
        for state in states:
            if state in UNREACHABLE:
                continue
            for name in table:
                if state == "StartAndEnd" or name not in INSTANCE_FREE:
                    cases.append((version, state, name))
    return cases


# ---------------------------------------------------------------------------------------------
# Tests


@pytest.fixture(scope="module")
def toy():
    return toy_model("MisuseToy", fail_at=FAIL_AT)


@pytest.fixture(scope="module")
def apis(toy, tmp_path_factory) -> dict[int, Api]:
    vr = {v.name: i for i, v in enumerate(toy.variables)}
    out = {}
    for version in (2, 3):
        fmu, unzipped = build(toy, version)
        library = platform_library(Path(unzipped), toy.identifier, version, windows=False)
        from models.fmu.build import fmu_guid

        out[version] = Api(version, ctypes.CDLL(str(library)), fmu_guid(fmu).encode(), vr)
    return out


@pytest.fixture(scope="module")
def reference(toy):
    u = toy_inputs(20, seed=5)
    return u, toy.simulate(u)


def test_every_state_of_both_tables_is_driven_or_documented_unreachable():
    for states, table, _ in TABLES.values():
        for state in states:
            assert state in RECIPES or state == "StartAndEnd" or state in UNREACHABLE, state
        assert all(allowed <= set(states) for allowed in table.values())
    assert len(FMI2_TABLE) == 44 and len(FMI3_TABLE) == 75  # every entry point of each standard
    assert len(_cases()) == 44 + 5 * (44 - 3) + 75 + 5 * (75 - 4)


def test_the_tables_name_exactly_the_functions_the_binaries_export(apis):
    from tests.helpers.fmu_support import exported_symbols

    for version, api in apis.items():
        assert exported_symbols(Path(api.dll._name)) == set(TABLES[version][1])


@pytest.mark.parametrize(("version", "state", "name"), _cases(),
                         ids=[f"fmi{v}-{s}-{n}" for v, s, n in _cases()])
def test_call_from_state(apis, reference, version, state, name):
    api = apis[version]
    _, table, following = TABLES[version]
    if state == "StartAndEnd":
        _check_instance_free(api, name)
        _check_dead_pointers(api, name)
        return
    c = api.instantiate()
    assert c.value
    recipe = RECIPES[state]
    if recipe:
        getattr(api, recipe)(c)
    k = Ctx(api, c)
    args = (_fmi2_args if version == 2 else _fmi3_args)(k)[name]()
    before = api.serialized(c)
    del api.log[:]
    status = api.call(name, *args)
    messages = " | ".join(m for _, m in api.log)
    if state in table[name] and name in REFUSED:
        assert status == 3 and REFUSED[name] in messages, messages
    elif state in table[name]:
        assert status == 0, messages
    else:
        assert status == 3, f"{name} from {state} returned {status}"
        assert "illegal call sequence" in messages and name in messages, messages
        assert api.serialized(c) == before  # nothing changed
    if name.endswith("FreeInstance") and status == 0:
        assert api.call(f"{api.prefix()}Terminate", c) == 3  # a dead pointer is refused
        return
    if status == 0:
        expected = following.get(name, state)
        assert api.mode(c) == 1 << MODE_BITS[expected], (name, expected)
    free_state = "fmi2FreeFMUstate" if version == 2 else "fmi3FreeFMUState"
    for s in k.states:
        if s.value:
            assert api.call(free_state, c, ctypes.byref(s)) == 0
    works_like_new(api, c, reference[1], reference[0])
    api.call(f"{api.prefix()}FreeInstance", c)


def _check_instance_free(api: Api, name: str) -> None:
    """The instance-free functions: versions and instantiation (refused for other interfaces)."""
    if name.endswith("GetVersion") or name.endswith("GetTypesPlatform"):
        text = api.fn(name, ctypes.c_char_p)()
        assert text == {"fmi2GetVersion": b"2.0", "fmi2GetTypesPlatform": b"default",
                        "fmi3GetVersion": b"3.0"}[name]
        return
    del api.log[:]
    if name == "fmi3InstantiateModelExchange":
        made = api.fn(name, VOID)(b"me", api.token, b"", 0, 0, None, api.logger3())
    elif name == "fmi3InstantiateScheduledExecution":
        made = api.fn(name, VOID)(b"se", api.token, b"", 0, 0, None, api.logger3(), None, None,
                                  None)
    else:
        made = api.instantiate().value
        assert made
        api.call(f"{api.prefix()}FreeInstance", VOID(made))
        return
    assert not made and "co-simulation only" in api.log[-1][1]


def _check_dead_pointers(api: Api, name: str) -> None:
    """Instance functions with no live instance (NULL, or freed) return Error, crash nothing."""
    if name in INSTANCE_FREE:
        return
    freed = api.instantiate()
    api.call(f"{api.prefix()}FreeInstance", freed)
    for c in (VOID(), freed):
        k = Ctx(api, c)
        status = api.call(name, *(_fmi2_args if api.version == 2 else _fmi3_args)(k)[name]())
        if not name.endswith("FreeInstance"):
            assert status == 3, (name, c)
