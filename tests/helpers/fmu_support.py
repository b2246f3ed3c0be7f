"""Helpers for the FMU tests: build a unit, drive it through fmpy's low-level FMI 2 API, run it
through fmpy's and libcosim's masters, and compare it with ``StepModel.simulate``."""

from __future__ import annotations

import atexit
import shutil
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, calloc, fmi2CallbackFunctions, free
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE as _Alloc
from fmpy.fmi2 import fmi2CallbackFreeMemoryTYPE as _Free
from fmpy.fmi2 import fmi2CallbackLoggerTYPE as _Logger

from models.fmu.build import FMU_SRC, ensure_fmu, standard_headers_dir
from models.fmu.step_model import StepModel

_CALLBACK_KEEPALIVE: list = []


@dataclass
class Slave:
    """One instance through fmpy's FMU2Slave, with every log message kept."""

    fmu: FMU2Slave
    log: list[tuple[int, str, str]] = field(default_factory=list)

    def messages(self, category: str | None = None) -> list[str]:
        return [m for _, c, m in self.log if category is None or c == category]

    def last_error(self) -> str:
        errors = [m for status, _, m in self.log if status >= 3]
        return errors[-1] if errors else ""


def open_slave(unzipped: Path, name: str = "instance", logging_on: bool = False,
               guid: str | None = None) -> Slave:
    """Load the FMU in ``unzipped`` and instantiate it (fmpy shares the loaded library)."""
    description = read_model_description(str(unzipped))
    fmu = FMU2Slave(guid=guid or description.guid, unzipDirectory=str(unzipped),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
    slave = Slave(fmu)

    def keep(_env, _instance, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        slave.log.append((status, category.decode() if category else "", text))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _Logger(keep)
    callbacks.allocateMemory = _Alloc(calloc)
    callbacks.freeMemory = _Free(free)
    _CALLBACK_KEEPALIVE.append(callbacks)
    fmu.instantiate(callbacks=callbacks, loggingOn=logging_on)
    return slave


def start(slave: Slave, parameters: dict[int, float] | None = None) -> None:
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    if parameters:
        slave.fmu.setReal(list(parameters), list(parameters.values()))
    slave.fmu.exitInitializationMode()


def vrs(model: StepModel, names) -> list[int]:
    index = {v.name: i for i, v in enumerate(model.variables)}
    return [index[n] for n in names]


def input_vrs(model: StepModel) -> list[int]:
    return vrs(model, [v.name for v in model.inputs])


def set_inputs(slave: Slave, model: StepModel, row: np.ndarray) -> None:
    for vr, v, value in zip(input_vrs(model), model.inputs, row, strict=True):
        if v.type == "Real":
            slave.fmu.setReal([vr], [float(value)])
        elif v.type == "Integer":
            slave.fmu.setInteger([vr], [int(value)])
        else:
            slave.fmu.setBoolean([vr], [bool(value)])


def get_outputs(slave: Slave, model: StepModel) -> np.ndarray:
    out = []
    for vr, v in zip(vrs(model, [v.name for v in model.outputs]), model.outputs, strict=True):
        getter = {"Real": slave.fmu.getReal, "Integer": slave.fmu.getInteger,
                  "Boolean": slave.fmu.getBoolean}[v.type]
        out.append(float(getter([vr])[0]))
    return np.array(out)


def run_slave(slave: Slave, model: StepModel, u: np.ndarray, first: int = 0,
              stride: int = 1) -> np.ndarray:
    """doStep over the rows of ``u`` (from step ``first``); the outputs after each step. With
    ``stride`` > 1 a master with communication steps of ``stride`` internal steps: it sets
    every ``stride``-th row and the unit holds it over the step."""
    rows = []
    for k in range(0, len(u), stride):
        set_inputs(slave, model, u[k])
        slave.fmu.doStep(currentCommunicationPoint=(first + k) * model.step_size,
                         communicationStepSize=stride * model.step_size)
        rows.append(get_outputs(slave, model))
    return np.array(rows)


def input_signals(model: StepModel, u: np.ndarray) -> np.ndarray:
    """fmpy's structured input array for the rows of ``u`` (one per internal step)."""
    types = {"Real": float, "Integer": np.int32, "Boolean": bool}
    dtype = [("time", float)] + [(v.name, types[v.type]) for v in model.inputs]
    signals = np.zeros(len(u), dtype=dtype)
    signals["time"] = np.arange(len(u)) * model.step_size
    for i, v in enumerate(model.inputs):
        signals[v.name] = u[:, i] > 0.5 if v.type == "Boolean" else u[:, i]
    return signals


def fmpy_outputs(fmu: Path, model: StepModel, u: np.ndarray,
                 parameters: dict[str, float] | None = None) -> np.ndarray:
    """fmpy.simulate_fmu over the record (``parameters`` by name); row k+1 of its result is
    y_k."""
    from fmpy import simulate_fmu

    names = [v.name for v in model.outputs]
    types = {v.name: v.type for v in model.parameters}
    start = {name: bool(value) if types[name] == "Boolean" else value
             for name, value in (parameters or {}).items()}
    result = simulate_fmu(str(fmu), start_time=0.0, stop_time=len(u) * model.step_size,
                          step_size=model.step_size, output_interval=model.step_size,
                          input=input_signals(model, u), output=names, start_values=start)
    return np.column_stack([result[n].astype(float) for n in names])


def libcosim_outputs(fmu: Path, model: StepModel, u: np.ndarray,
                     parameters: dict[str, float] | None = None) -> np.ndarray:
    """The same record through libcosim (a second, independent master), ``parameters`` set as
    initial values."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(round(model.step_size * 1e9))
    index = execution.add_local_slave(CosimLocalSlave(str(fmu), "unit"))
    for name, value in (parameters or {}).items():
        variable = next(v for v in model.parameters if v.name == name)
        (vr,) = vrs(model, [name])
        if variable.type == "Boolean":
            assert execution.boolean_initial_value(index, vr, bool(value))
        else:
            assert execution.real_initial_value(index, vr, float(value))
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    setters = {"Real": override.slave_real_values, "Integer": override.slave_integer_values,
               "Boolean": override.slave_boolean_values}
    getters = {"Real": observer.last_real_values, "Integer": observer.last_integer_values,
               "Boolean": observer.last_boolean_values}
    casts = {"Real": float, "Integer": int, "Boolean": lambda v: bool(v > 0.5)}
    in_vrs = input_vrs(model)
    out_vrs = vrs(model, [v.name for v in model.outputs])
    rows = []
    for row in u:
        for vr, v, value in zip(in_vrs, model.inputs, row, strict=True):
            assert setters[v.type](index, [vr], [casts[v.type](value)])
        assert execution.step(1)
        rows.append([float(getters[v.type](index, [vr])[0])
                     for vr, v in zip(out_vrs, model.outputs, strict=True)])
    return np.array(rows)


def assert_matches(actual: np.ndarray, reference: np.ndarray, names, tol: float = 1e-12) -> None:
    """Absolute difference within ``tol`` on signals normalised by their largest magnitude."""
    assert actual.shape == reference.shape
    for j, name in enumerate(names):
        scale = max(1.0, float(np.max(np.abs(reference[:, j]))))
        error = float(np.max(np.abs(actual[:, j] - reference[:, j]))) / scale
        assert error <= tol, f"{name}: normalised error {error:.3g} > {tol:g}"


_BUILT: dict[tuple[int, int], tuple[Path, Path]] = {}
_BY_GUID: dict[str, tuple[Path, Path]] = {}
_SESSION_ROOT: list[Path] = []


def session_root() -> Path:
    """One folder per test process for every FMU it builds (removed when the process ends)."""
    if not _SESSION_ROOT:
        root = Path(tempfile.mkdtemp(prefix="salient-seat-test-fmus-"))
        atexit.register(shutil.rmtree, root, ignore_errors=True)
        _SESSION_ROOT.append(root)
    return _SESSION_ROOT[0]


def build(model: StepModel, fmi_version: int = 2) -> tuple[Path, Path]:
    """The FMU of ``model`` (FMI ``fmi_version``) and its extracted folder: the FMU comes from
    the build cache (:func:`models.fmu.build.ensure_fmu`, keyed by the GUID that hashes every
    input, shared by parallel test processes and kept between runs), so a model is compiled
    once; the extracted folder is made once per test process. Treat both as read-only."""
    key = (id(model), fmi_version)
    if key not in _BUILT:
        fmu = ensure_fmu(model, fmi_version)  # the build cache, shared by test processes
        guid = fmu.parent.name
        if guid not in _BY_GUID:
            root = session_root() / f"{model.identifier}-fmi{fmi_version}-{len(_BY_GUID)}"
            unzipped = Path(extract(str(fmu), unzipdir=str(root / "unzipped")))
            _BY_GUID[guid] = (fmu, unzipped)
        _BUILT[key] = _BY_GUID[guid]
        _KEEP_ALIVE.append(model)
    return _BUILT[key]


_KEEP_ALIVE: list[StepModel] = []  # ids in _BUILT stay unique while the models live


def strip_binary(fmu: Path, target: Path) -> Path:
    """A copy of ``fmu`` without binaries/ (a source-only FMU)."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    return target


def exported_symbols(library: Path) -> set[str]:
    run = subprocess.run(["nm", "-D", "--defined-only", str(library)], check=True,
                         capture_output=True, text=True)
    return {line.split()[-1] for line in run.stdout.splitlines() if line.strip()}


def compile_driver(target: Path, driver: str = "bench_driver") -> Path:
    """Compile the C master ``fmu_src/tools/<driver>.c`` (warnings are errors): the FMI 2.0
    drivers with ``driver_common.c``, ``fmi3_step_driver`` alone."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    assert compiler, "no C compiler"
    sources = [str(FMU_SRC / "tools" / f"{driver}.c")]
    if not driver.startswith("fmi3"):
        sources.append(str(FMU_SRC / "tools" / "driver_common.c"))
    subprocess.run([compiler, "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror",
                    "-I", str(standard_headers_dir()), *sources,
                    "-o", str(target), "-ldl", "-lm"], check=True, capture_output=True)
    return target
