"""FMU speed: one 5 ms step of SalientSeat

- from C (fmu_src/tools/bench_driver.c: setReal + doStep + getReal, 1e6 steps): target <= 4.5 us
  (2 us until the unit carried the coupled model, the ground's identification and the base's
  pitch estimate, which the generated step evaluates whatever the design selects: measured 1.9
  us before them, 2.1-2.2 us with them; -O3 measured no faster than -O2; 2.5 us until the
  identification read its own signal path, a second conditioning and decomposition: 2.5 us
  before it, 4.1 us with it, the fastest of five interleaved runs each on a shared machine;
  since the step has two branches, a told ground's, which the default design runs, evaluates
  neither that signal path nor the least squares: 21.2 thousand machine instructions per step
  through the driver against 33.2 thousand, counted by valgrind's cachegrind),
- the same with ``base_identify`` (the identifying branch), reported with its ratio to the
  told ground's,
- through fmpy's FMU2Slave (setReal of all inputs, doStep, getReal/getInteger of all outputs):
  target <= 30 us,
- and the same step evaluated by CasADi from Python, for comparison;

``test_step_cost_ratios`` reports all three and their ratios in ``extra_info`` (and on stdout).
"""

from __future__ import annotations

import json
import subprocess
import time

import numpy as np
import pytest

from models.fmu.registry import unit_model
from models.machine import load_machine
from tests.helpers.compliant_base import compliant_base_record
from tests.helpers.fmu_support import build, compile_driver, open_slave, start, vrs

C_STEPS = 1_000_000
C_TARGET_NS = 4500.0
FMPY_TARGET_US = 30.0


@pytest.fixture(scope="module")
def unit():
    machine = load_machine()
    model = unit_model("SalientSeat", machine)
    rec = compliant_base_record(machine, 10.0, 1.0)
    return model, np.column_stack([rec.q, rec.F, rec.dq[:, 0]])


@pytest.fixture(scope="module")
def built(unit, tmp_path_factory):
    model, _ = unit
    root = tmp_path_factory.mktemp("bench")
    _, unzipped = build(model)
    return unzipped, compile_driver(root / "bench_driver")


def _real_vrs(model, variables):
    return vrs(model, [v.name for v in variables if v.type == "Real"])


def c_ns_per_step(unit, built, tmp_path_factory, steps: int = C_STEPS,
                  booleans: tuple[str, ...] = ()) -> float:
    """ns per step from the C driver; ``booleans`` names Boolean parameters set true."""
    return c_driver_run(unit, built, tmp_path_factory, steps, booleans)["ns_per_step"]


def c_driver_run(unit, built, tmp_path_factory, steps: int, booleans: tuple[str, ...]) -> dict:
    model, u = unit
    unzipped, driver = built
    inputs = tmp_path_factory.mktemp("driver") / "inputs.bin"
    np.ascontiguousarray(u, dtype="<f8").tofile(inputs)
    library = unzipped / "binaries" / "linux64" / f"{model.identifier}.so"
    guid = (unzipped / "modelDescription.xml").read_text().split('guid="')[1].split('"')[0]
    command = [str(driver), str(library), guid, str(steps), "--step", repr(model.step_size),
               "--inputs", ",".join(map(str, _real_vrs(model, model.inputs))),
               "--outputs", ",".join(map(str, _real_vrs(model, model.outputs))),
               "--input-file", str(inputs),
               *[part for vr in vrs(model, list(booleans)) for part in ("--set-boolean",
                                                                         f"{vr}=1")]]
    run = subprocess.run(command, check=True, capture_output=True, text=True)
    return json.loads(run.stdout)


class FmpyStepper:
    """setReal of the inputs, doStep, get of every output: one co-simulation step via fmpy."""

    def __init__(self, model, u, unzipped):
        self.model, self.u = model, u
        self.slave = open_slave(unzipped, "bench")
        start(self.slave)
        self.in_vrs = vrs(model, [v.name for v in model.inputs])
        self.reals = _real_vrs(model, model.outputs)
        self.ints = vrs(model, [v.name for v in model.outputs if v.type == "Integer"])
        self.bools = vrs(model, [v.name for v in model.outputs if v.type == "Boolean"])
        self.k = 0

    def __call__(self):
        fmu, k = self.slave.fmu, self.k
        fmu.setReal(self.in_vrs, self.u[k % len(self.u)].tolist())
        fmu.doStep(currentCommunicationPoint=k * self.model.step_size,
                   communicationStepSize=self.model.step_size)
        out = fmu.getReal(self.reals)
        if self.ints:
            fmu.getInteger(self.ints)
        if self.bools:
            fmu.getBoolean(self.bools)
        self.k += 1
        return out

    def close(self):
        self.slave.fmu.freeInstance()


class CasadiStepper:
    """The same step through CasADi's Python interface (state carried between calls)."""

    def __init__(self, model, u):
        self.model, self.u = model, u
        self.p = model.default_parameters()
        self.x, self.c = model.init(self.p)
        self.k = 0

    def __call__(self):
        self.x, y = self.model.step(self.x, self.u[self.k % len(self.u)], self.p, self.c)
        self.k += 1
        return y


def _per_step(stepper, steps: int) -> float:
    for _ in range(min(200, steps)):
        stepper()
    t0 = time.perf_counter()
    for _ in range(steps):
        stepper()
    return (time.perf_counter() - t0) / steps


def test_c_driver_step(benchmark, unit, built, tmp_path_factory):
    ns = benchmark.pedantic(c_ns_per_step, args=(unit, built, tmp_path_factory),
                            rounds=1, iterations=1)
    benchmark.extra_info.update(ns_per_step=ns, target_ns=C_TARGET_NS, unit=unit[0].identifier)
    assert ns < 10 * C_TARGET_NS


def test_c_driver_step_identifying(benchmark, unit, built, tmp_path_factory):
    """The step with ``base_identify``: the branch with the ground's identification, and its
    cost over the told ground's (``tests/fmu_src/test_salient_seat_fmu.py`` checks that the
    FMU evaluates that branch)."""
    def both():
        return (c_driver_run(unit, built, tmp_path_factory, C_STEPS // 4, ("base_identify",)),
                c_driver_run(unit, built, tmp_path_factory, C_STEPS // 4, ()))

    identifying, told = benchmark.pedantic(both, rounds=1, iterations=1)
    benchmark.extra_info.update(ns_per_step=identifying["ns_per_step"],
                                told_ns_per_step=told["ns_per_step"],
                                identifying_over_told=identifying["ns_per_step"]
                                / told["ns_per_step"], unit=unit[0].identifier)
    assert identifying["ns_per_step"] < 10 * C_TARGET_NS


def test_fmpy_step(benchmark, unit, built):
    stepper = FmpyStepper(*unit, built[0])
    try:
        benchmark(stepper)
        per_step = _per_step(stepper, 2000)
        benchmark.extra_info.update(us_per_step=1e6 * per_step,
                                    target_us=FMPY_TARGET_US, unit=unit[0].identifier)
        out = stepper()
        assert per_step > 0 and len(out) == len(stepper.reals) and np.all(np.isfinite(out))
    finally:
        stepper.close()


def test_casadi_python_step(benchmark, unit):
    stepper = CasadiStepper(*unit)
    benchmark(stepper)
    per_step = _per_step(stepper, 2000)
    benchmark.extra_info.update(us_per_step=1e6 * per_step, unit=unit[0].identifier)
    y = np.asarray(stepper().full()).ravel()
    assert per_step > 0 and y.size == len(unit[0].outputs) and np.all(np.isfinite(y))


def test_step_cost_ratios(benchmark, unit, built, tmp_path_factory):
    def measure():
        c = 1e-9 * c_ns_per_step(unit, built, tmp_path_factory, 200_000)
        stepper = FmpyStepper(*unit, built[0])
        try:
            fmpy = _per_step(stepper, 3000)
        finally:
            stepper.close()
        casadi = _per_step(CasadiStepper(*unit), 3000)
        return c, fmpy, casadi

    c, fmpy, casadi = benchmark.pedantic(measure, rounds=1, iterations=1)
    figures = {
        "unit": unit[0].identifier,
        "c_driver_ns_per_step": 1e9 * c,
        "fmpy_us_per_step": 1e6 * fmpy,
        "casadi_python_us_per_step": 1e6 * casadi,
        "real_time_factor_c": unit[0].step_size / c,
        "fmpy_over_c": fmpy / c,
        "casadi_python_over_c": casadi / c,
        "casadi_python_over_fmpy": casadi / fmpy,
    }
    benchmark.extra_info.update(figures)
    print("\nFMU step cost:", json.dumps(figures, indent=2))
    assert fmpy < 10 * FMPY_TARGET_US * 1e-6
