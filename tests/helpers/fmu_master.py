"""A master of one unit's FMU as an importer drives it (FMI 2.0 through fmpy's FMU2Slave, 3.0
through FMU3Slave), and input records on the units' 5 ms grid, for the FMU tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from tests.helpers.compliant_base import compliant_base_record
from tests.helpers.fmu_support import open_slave

#: The units' internal step (s): the grid the records' rows lie on.
H = 0.005


def grid_record(model, machine, seconds: float) -> np.ndarray:
    """One input row per 5 ms grid point: the compliant base's signals for the seat (every
    input in range, none frozen), smooth valve commands for the plant."""
    n = round(seconds / H)
    if model.identifier == "SalientSeat":
        rec = compliant_base_record(machine, seconds, 1.0)
        return np.column_stack([rec.q, rec.F, rec.dq[:, 0]])[:n]
    t = np.arange(n) * H
    return np.column_stack([0.08 * np.sin(2 * np.pi * (0.7 + 0.4 * j) * t + j)
                            for j in range(len(model.inputs))])


class Master:
    """One instance of a unit's FMU (FMI 2.0 through FMU2Slave, 3.0 through FMU3Slave), driven as
    an importer does: every input set, doStep, every output read; error messages kept."""

    def __init__(self, model, unzipped: Path, version: int, logging_on: bool = False,
                 early_return_allowed: bool = False):
        self.model, self.version = model, version
        self.errors: list[str] = []
        self.messages: list[tuple[str, str]] = []
        if version == 2:
            self.slave = open_slave(unzipped, "master", logging_on=logging_on)
            self.fmu = self.slave.fmu
        else:
            description = read_model_description(str(unzipped))
            self.fmu = FMU3Slave(guid=description.guid, unzipDirectory=str(unzipped),
                                 modelIdentifier=model.identifier, instanceName="master")

            def keep(_env, status, category, message):
                text = message.decode("utf-8", "replace") if message else ""
                self.messages.append((category.decode() if category else "", text))
                if status >= 3:
                    self.errors.append(text)

            self.fmu.instantiate(loggingOn=logging_on, earlyReturnAllowed=early_return_allowed,
                                 logMessage=keep)
        self.vr = {v.name: i for i, v in enumerate(model.variables)}
        self.inputs = [self.vr[v.name] for v in model.inputs]
        self.kinds = {kind: [(i, self.vr[v.name]) for i, v in enumerate(model.outputs)
                             if v.type == kind] for kind in ("Real", "Integer", "Boolean")}

    def last_error(self) -> str:
        return self.slave.last_error() if self.version == 2 else (self.errors or [""])[-1]

    def category_messages(self, category: str) -> list[str]:
        if self.version == 2:
            return self.slave.messages(category)
        return [m for c, m in self.messages if c == category]

    def initialize(self, start_time: float = 0.0, stop_time: float | None = None,
                   parameters: dict[str, float] | None = None) -> None:
        if self.version == 2:
            self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time)
        for name, value in (parameters or {}).items():
            self.set_parameter(name, value)
        self.fmu.exitInitializationMode()

    def set_parameter(self, name: str, value: float) -> None:
        kind = next(v.type for v in self.model.parameters if v.name == name)
        if kind == "Real":
            (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(
                [self.vr[name]], [float(value)])
        elif kind == "Integer":
            (self.fmu.setInteger if self.version == 2 else self.fmu.setInt32)(
                [self.vr[name]], [int(value)])
        else:
            self.fmu.setBoolean([self.vr[name]], [bool(value)])

    def set_inputs(self, row: np.ndarray) -> None:
        (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(
            self.inputs, [float(v) for v in row])

    def do_step(self, t: float, h: float):
        """doStep; FMI 3.0's (eventHandlingNeeded, terminate, earlyReturn, lastSuccessfulTime)."""
        return self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def outputs(self) -> np.ndarray:
        y = np.empty(len(self.model.outputs))
        getters = ({"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                    "Boolean": self.fmu.getBoolean} if self.version == 2 else
                   {"Real": self.fmu.getFloat64, "Integer": self.fmu.getInt32,
                    "Boolean": self.fmu.getBoolean})
        for kind, pairs in self.kinds.items():
            if pairs:
                y[[i for i, _ in pairs]] = getters[kind]([vr for _, vr in pairs])
        return y

    def refused(self, call, *args, match: str) -> None:
        with pytest.raises(FMICallException):
            call(*args)
        assert match in self.last_error(), self.last_error()

    def close(self) -> None:
        self.fmu.freeInstance()
