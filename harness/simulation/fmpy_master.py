"""The fmpy master: scenario driver → ExcavatorPlant.fmu → SalientSeat.fmu, or a recorded log
→ SalientSeat.fmu, through FMI 2.0 or FMI 3.0 FMUs alike.

Both FMUs through fmpy at the 5 ms macro step. Per step k, at ``t_k = k·dt``, the driver reads
the reference at ``t_k`` and the encoders' last measurement (at k = 0 what the plant FMU reports
after initialisation), the plant steps to ``t_{k+1}``, and the seat unit steps with the plant's
outputs. A second plant instance, the counterfactual twin (:mod:`harness.simulation.twin`: the
soil off), steps beside it on the same commands. The direct backend
(:mod:`harness.simulation.direct`) gives the same signals in process.

A row of the signal table is the time ``t_{k+1}`` at the end of step k. In a log replay
(:func:`run_log_fmu`) the seat unit steps once per row of the log, with that row's inputs, from
the row before; its outputs are that row's. Errors inside an FMU surface as :class:`CosimError`
carrying the FMU's own log.

One master serves both FMI versions: :class:`_Slave` reads the version from the FMU's
modelDescription and binds fmpy's ``FMU2Slave`` or ``FMU3Slave``, its initialisation calls and
its typed getters and setters (FMI 3.0's ``Float64``/``Int32`` for FMI 2.0's
``Real``/``Integer``); the loop above is the same for both. The FMUs of one run share a version,
which the run's metadata records (``fmi_version``).

Each FMU is unpacked into a temporary folder of its own, which is removed when the instance is
freed, whether the run ends normally, with an error or by an interrupt.
"""

from __future__ import annotations

import contextlib
import shutil
import signal
import sys
import tempfile
import threading
from ctypes import CFUNCTYPE, byref, c_char_p, c_int, c_void_p
from pathlib import Path

import numpy as np
import pandas as pd

from harness.errors import CosimError, Terminated
from harness.logs import LogRecord
from harness.runs import Run, empty_events
from harness.scenario import Scenario
from harness.signals import column_name, seat_input_columns
from harness.simulation.driver import Driver
from harness.simulation.events import events_table
from harness.simulation.twin import TWIN_OUTPUTS, TWIN_PARAMETERS, soil_truth
from models.fmu.model_description import FMI3_TYPES
from models.fmu.registry import unit_model
from models.machine import Machine
from models.plant.model import EVENT_KINDS, output_columns, output_names, plant_model

#: Simulated seconds beyond which a run shows a progress bar.
PROGRESS_AFTER_S = 60.0


def _fmi_error() -> type[Exception]:
    """The exception fmpy raises when an FMI call returns an error status (either version)."""
    from fmpy.fmi1 import FMICallException

    return FMICallException


#: The variable table's type names, by their FMI 3.0 names.
TABLE_TYPES = {fmi3: ours for ours, fmi3 in FMI3_TYPES.items()}
#: fmpy's getter and setter of each type, by FMI version.
ACCESSORS = {
    2: {"Real": ("getReal", "setReal"), "Integer": ("getInteger", "setInteger"),
        "Boolean": ("getBoolean", "setBoolean")},
    3: {"Real": ("getFloat64", "setFloat64"), "Integer": ("getInt32", "setInt32"),
        "Boolean": ("getBoolean", "setBoolean")},
}


class _Slave:
    """One FMU instance through fmpy's FMI 2.0 or FMI 3.0 API (as the FMU's modelDescription
    says), with its log kept for error messages. Variable types go by their FMI 2.0 names
    (``Real``, ``Integer``, ``Boolean``) in both versions.

    A context manager: leaving it frees the instance and removes the unpacked FMU."""

    def __init__(self, path: Path, name: str) -> None:
        from fmpy import extract, read_model_description

        self.description = read_model_description(str(path))
        self.version = int(self.description.fmiVersion.split(".")[0])
        if self.version not in ACCESSORS:
            raise CosimError(f"{path}: an FMI {self.description.fmiVersion} FMU; the harness"
                             " runs FMI 2.0 and FMI 3.0 co-simulation FMUs")
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.types = {v.name: TABLE_TYPES.get(v.type, v.type) if self.version == 3 else v.type
                      for v in self.description.modelVariables}
        self.log: list[str] = []
        self.name = name
        self.fmu = None
        self._unzipped = tempfile.mkdtemp(prefix=f"salient-seat-{name}-")
        try:
            extract(str(path), unzipdir=self._unzipped)
            self._instantiate()
        except BaseException:
            shutil.rmtree(self._unzipped, ignore_errors=True)
            raise
        self.getters = {kind: getattr(self.fmu, get) for kind, (get, _)
                        in ACCESSORS[self.version].items()}
        self.setters = {kind: getattr(self.fmu, put) for kind, (_, put)
                        in ACCESSORS[self.version].items()}
        self.set_reals = self.setters["Real"]
        self._error = _fmi_error()

    def _keep(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        self.log.append(f"[{category.decode() if category else ''}] {text}")

    def _instantiate(self) -> None:
        arguments = {"guid": self.description.guid, "unzipDirectory": self._unzipped,
                     "modelIdentifier": self.description.coSimulation.modelIdentifier,
                     "instanceName": self.name}
        self.fmu = self._fmi2(arguments) if self.version == 2 else self._fmi3(arguments)

    def _fmi2(self, arguments: dict[str, str]):
        from fmpy.fmi2 import FMU2Slave, calloc, fmi2CallbackFunctions, free
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE as Alloc
        from fmpy.fmi2 import fmi2CallbackFreeMemoryTYPE as Free
        from fmpy.logging import addLoggerProxy

        fmu = FMU2Slave(**arguments)
        logger_type = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
        self._callbacks = fmi2CallbackFunctions()
        self._logger = logger_type(lambda _env, _instance, status, category, message:
                                   self._keep(status, category, message))
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = Alloc(calloc)
        self._callbacks.freeMemory = Free(free)
        addLoggerProxy(byref(self._callbacks))  # formats FMI 2.0's variadic messages
        try:
            fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:  # fmpy raises a bare Exception when instantiate returns NULL
            fmu.freeLibrary()
            raise self.fail("instantiation", exc) from exc
        return fmu

    def _fmi3(self, arguments: dict[str, str]):
        from fmpy.fmi3 import FMU3Slave

        fmu = FMU3Slave(**arguments)
        try:  # fmpy keeps the callback alive on the instance
            fmu.instantiate(loggingOn=True, logMessage=lambda _env, status, category, message:
                            self._keep(status, category, message))
        except Exception as exc:
            fmu.freeLibrary()
            raise self.fail("instantiation", exc) from exc
        return fmu

    def __enter__(self) -> _Slave:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def fail(self, what: str, exc: Exception) -> CosimError:
        tail = "\n  ".join(self.log[-20:]) or "(the FMU logged nothing)"
        return CosimError(f"{self.name}: {what} failed ({exc}); FMU log:\n  {tail}")

    def setup(self, parameters: dict[str, float], t_stop: float, t_start: float = 0.0) -> None:
        try:
            if self.version == 2:
                self.fmu.setupExperiment(startTime=t_start, stopTime=t_stop)
                self.fmu.enterInitializationMode()
            else:
                self.fmu.enterInitializationMode(startTime=t_start, stopTime=t_stop)
            self.set(parameters)
            self.fmu.exitInitializationMode()
        except _fmi_error() as exc:
            raise self.fail("initialisation", exc) from exc

    def set(self, values: dict[str, float]) -> None:
        casts = {"Real": float, "Integer": int, "Boolean": bool}
        for kind, cast in casts.items():
            chosen = {k: v for k, v in values.items() if self.types[k] == kind}
            if chosen:
                self.setters[kind]([self.vr[k] for k in chosen], [cast(v) for v in chosen.values()])

    def step(self, t: float, h: float, input_vrs: list[int], values: np.ndarray) -> None:
        """Set the Real inputs ``input_vrs`` to ``values``, then ``doStep(t, h)``; an error
        status becomes a :class:`CosimError` carrying the FMU's log."""
        try:
            self.set_reals(input_vrs, list(values))
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except self._error as exc:
            raise self.fail(f"step from t = {t:g} s to {t + h:g} s", exc) from exc

    def close(self) -> None:
        """Terminate (when the instance got that far), free, and remove the unpacked FMU;
        never masks an earlier error."""
        try:
            if self.fmu is not None:
                try:
                    self.fmu.terminate()
                except _fmi_error():  # terminate is illegal before initialisation completed
                    self.log.append("[harness] terminate refused; freeing the instance")
                self.fmu.freeInstance()
                self.fmu = None
        finally:
            shutil.rmtree(self._unzipped, ignore_errors=True)


def run_version(*slaves: _Slave) -> int:
    """The FMI major version of a run's FMUs; one run runs one version."""
    versions = {slave.name: slave.version for slave in slaves}
    if len(set(versions.values())) > 1:
        raise CosimError("the FMUs of one run must share an FMI version; got "
                         + ", ".join(f"{name} FMI {v}.0" for name, v in versions.items()))
    return next(iter(versions.values()))


def _reader(slave: _Slave, names: list[str]):
    """A function returning the current values of ``names`` (as floats, in that order)."""
    groups: dict[str, list[tuple[int, int]]] = {"Real": [], "Integer": [], "Boolean": []}
    for i, name in enumerate(names):
        groups[slave.types[name]].append((i, slave.vr[name]))
    plan = [(slave.getters[kind], [i for i, _ in items], [vr for _, vr in items])
            for kind, items in groups.items() if items]
    out = np.empty(len(names))

    def read() -> np.ndarray:
        for getter, index, vrs in plan:
            out[index] = getter(vrs)
        return out.copy()

    return read


class _Interrupts:
    """Ctrl-C (and SIGTERM where the command line turns it into one) noted while FMU code
    runs, acted on between steps.

    An FMU calls back into Python (its logger) from C; ctypes prints and drops an exception
    raised inside such a callback, so a KeyboardInterrupt that lands there would be lost. While
    this guard is active, the signal only sets a flag; :meth:`check` raises the
    KeyboardInterrupt (:class:`~harness.errors.Terminated` for SIGTERM) in the master's own
    code, where the usual clean-up runs.
    """

    def __init__(self) -> None:
        self.received: int | None = None

    def note(self, signum: int, _frame: object) -> None:
        if self.received != signal.SIGTERM:
            self.received = signum

    def check(self) -> None:
        if self.received == signal.SIGTERM:
            raise Terminated
        if self.received is not None:
            raise KeyboardInterrupt


@contextlib.contextmanager
def _deferred_interrupts():
    guard = _Interrupts()
    if threading.current_thread() is not threading.main_thread():
        yield guard  # signals reach only the main thread; nothing to defer here
        return
    deferred = [signal.SIGINT]
    if callable(signal.getsignal(signal.SIGTERM)):  # SIGTERM raises (the command line's)
        deferred.append(signal.SIGTERM)
    previous = {signum: signal.signal(signum, guard.note) for signum in deferred}
    try:
        yield guard
        guard.check()
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _progress(total: int, label: str):
    """A progress bar on stderr for long runs (tqdm), or nothing."""
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, desc=label, unit="step", file=sys.stderr, mininterval=0.5,
                leave=False)


def run_fmu(
    scenario: Scenario,
    seat_overrides: dict[str, float],
    plant_fmu: Path,
    seat_fmu: Path,
    progress: bool | None = None,
) -> Run:
    """Scenario → driver → ExcavatorPlant.fmu → SalientSeat.fmu through fmpy."""
    machine = scenario.machine
    n = machine.n
    plant_unit = plant_model(machine)
    dt = plant_unit.step_size
    steps = round(scenario.duration / dt)
    with (_deferred_interrupts() as interrupts, _Slave(plant_fmu, "ExcavatorPlant") as plant,
          _Slave(plant_fmu, "ExcavatorPlantTwin") as twin,
          _Slave(seat_fmu, "SalientSeat") as seat):
        version = run_version(plant, twin, seat)
        plant.setup(scenario.plant_overrides(), steps * dt)  # the FMUs refuse steps past it
        twin.setup(scenario.plant_overrides() | TWIN_PARAMETERS, steps * dt)
        seat.setup(seat_overrides, steps * dt)
        plant_out = output_names(n)
        seat_unit = unit_model("SalientSeat", machine)
        seat_in = [v.name for v in seat_unit.inputs]
        seat_out = [v.name for v in seat_unit.outputs]
        commands = [v.name for v in plant_unit.inputs]
        read_plant = _reader(plant, plant_out)
        read_seat = _reader(seat, seat_out)
        read_twin = _reader(twin, list(TWIN_OUTPUTS))
        twin_rows = np.empty((steps, len(TWIN_OUTPUTS)))
        sensor_index = [plant_out.index(c) for c in seat_input_columns(n)]
        seat_vr = [seat.vr[name] for name in seat_in]
        command_vr = [plant.vr[name] for name in commands]
        driver = Driver(scenario, dt)
        measured = read_plant()[:n]  # what the plant reports at its start time
        rows = np.empty((steps, len(plant_out) + len(commands) + len(seat_out)))
        bar = _progress(steps, scenario.name) if (
            progress if progress is not None else scenario.duration > PROGRESS_AFTER_S) else None
        try:
            for k in range(steps):
                interrupts.check()
                t = k * dt
                u = driver.command(t, measured)
                plant.step(t, dt, command_vr, u)
                y = read_plant()
                twin.step(t, dt, command_vr, u)
                twin_rows[k] = read_twin()
                seat.step(t, dt, seat_vr, y[sensor_index])
                rows[k] = np.concatenate([y, u, read_seat()])
                measured = y[:n]
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
    columns = [*output_columns(n), *[f"u{k}" for k in range(2, n + 1)],
               *[column_name(name) for name in seat_out]]
    signals = pd.DataFrame(rows, columns=columns)
    signals.insert(0, "t", np.arange(steps) * dt + dt)
    signals = soil_truth(signals, twin_rows)
    for flag in EVENT_KINDS:
        signals[flag] = signals[flag] > 0.5
    return Run(signals, events_table(signals), machine,
               {"backend": "fmu", "fmi_version": version})


def run_log_fmu(record: LogRecord, machine: Machine, seat_overrides: dict[str, float],
                seat_fmu: Path, progress: bool | None = None) -> Run:
    """A recorded log through SalientSeat.fmu in place of the plant (no truth, no events): the
    same signals as :func:`harness.simulation.direct.run_log`, from the FMU's binary."""
    unit = unit_model("SalientSeat", machine)
    dt = unit.step_size
    steps = len(record.t)
    t_start = float(record.t[0]) - dt
    with _deferred_interrupts() as interrupts, _Slave(seat_fmu, "SalientSeat") as seat:
        seat.setup(seat_overrides, t_start + steps * dt, t_start)
        seat_out = [v.name for v in unit.outputs]
        read_seat = _reader(seat, seat_out)
        seat_vr = [seat.vr[v.name] for v in unit.inputs]
        rows = np.empty((steps, len(seat_out)))
        duration = steps * dt
        bar = _progress(steps, "log") if (
            progress if progress is not None else duration > PROGRESS_AFTER_S) else None
        try:
            for k in range(steps):
                interrupts.check()
                t = t_start + k * dt
                seat.step(t, dt, seat_vr, record.u[k])
                rows[k] = read_seat()
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
    inputs = pd.DataFrame(record.u, columns=list(record.columns))
    inputs.insert(0, "t", record.t)
    outputs = pd.DataFrame(rows, columns=[column_name(name) for name in seat_out])
    return Run(pd.concat([inputs, outputs], axis=1), empty_events(), machine,
               {"backend": "fmu", "fmi_version": seat.version, "log_notes": list(record.notes)})
