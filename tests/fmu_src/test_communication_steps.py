"""The FMUs take any master's steps (models/README.md §5, fmu_src/README.md "Run-time
behaviour"), for both units and both FMI versions, through fmpy's FMU2Slave / FMU3Slave and, for
the long runs, through the C masters of fmu_src/tools/:

- any step h > 0: fed inputs that change only on the 5 ms grid, steps of 1, 2, 2.5 and 3.3 ms
  give the 5 ms reference (``StepModel.simulate``) bit for bit after every call, on and between
  the grid points; a 0.1 s step gives the 5 ms reference fed the same inputs held over it;
- time follows the master: 10⁶ steps of ``t += h`` from a start time of 1e9 s are all accepted
  (and ``lastSuccessfulTime`` is the master's own time);
- a defined stop time is enforced, and a stop time before the start time refused;
- stale input counts communication points: inputs that change at every 0.505 s point are never
  stale, inputs frozen across two such points are;
- the largest step bounds a call's work; FMI 3.0 never returns early (not declared).
"""

from __future__ import annotations

import json
import subprocess
from fractions import Fraction

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from models.fmu.model_description import MAX_COMMUNICATION_STEP
from models.fmu.registry import unit_model
from models.machine import load_machine
from models.seat.variables import STATUS_FADING, STATUS_STALE
from tests.helpers.fmu_master import H, Master, grid_record
from tests.helpers.fmu_support import build, compile_driver
from tests.helpers.replay import platform_library

UNITS = ("SalientSeat", "ExcavatorPlant")
#: Rounds a master's time to the grid point it has reached: far above the rounding of t
#: (1e-16 s at these times), far below the 0.1 ms that 3.3 ms steps come nearest a grid point.
GRID_ROUNDING = 1e-6


@pytest.fixture(scope="module")
def machine():
    return load_machine()


@pytest.fixture(scope="module")
def models(machine):
    return {name: unit_model(name, machine) for name in UNITS}


@pytest.fixture(scope="module")
def records(models, machine):
    return {name: grid_record(model, machine, 1.2) for name, model in models.items()}


@pytest.fixture
def master(models):
    """``master(unit, version, **options)``: a Master of the unit's FMU, freed afterwards."""
    made: list[Master] = []

    def make(name: str, version: int, **options) -> Master:
        made.append(Master(models[name], build(models[name], version)[1], version, **options))
        return made[-1]

    yield make
    for m in made:
        m.close()


def grid_points(t: float) -> int:
    """The number of 5 ms grid points at or before time t (from a start time of 0)."""
    return int(np.floor(t / H + GRID_ROUNDING))


# ---------------------------------------------------------------------------------------------
# Any step h > 0


@pytest.mark.parametrize("h", [0.001, 0.002, 0.0025, 0.0033])
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", UNITS)
def test_steps_up_to_5_ms_give_the_5_ms_outputs_bit_for_bit(master, models, records, name,
                                                            version, h):
    """After every call the outputs are those of the last grid point reached: on the grid the
    5 ms run's, between grid points held (at most one internal step old)."""
    model, u = models[name], records[name]
    reference = model.simulate(u)
    unit = master(name, version)
    unit.initialize()
    t, checked = 0.0, set()
    while grid_points(t + h) < len(u):
        unit.set_inputs(u[grid_points(t)])  # the grid sample in force at the point
        unit.do_step(t, h)
        t += h
        k = grid_points(t)
        if k:
            np.testing.assert_array_equal(unit.outputs(), reference[k - 1])
            checked.add(k)
    assert checked == set(range(1, len(u)))  # every grid point was read, none skipped


#: Masters that step the FMU's own 5 ms, as ``(name, start time, steps)``: ``t += h`` from 0
#: falls 5.1 ps short of the grid point at its 17,059th step (85.295 s); at 3.2e7 s (a year of
#: Unix-like time) it loses 1.0 ns a step.
ROUNDING_MASTERS = (("t += h", 0.0, 17_100), ("t += h", 3.2e7, 2_000),
                    ("differences of t0 + k h", 3.2e7, 2_000))


@pytest.fixture(scope="module")
def long_runs(models, records):
    """Per unit, inputs for the longest of :data:`ROUNDING_MASTERS` (the grid record repeated)
    and the reference's outputs for them."""
    steps = max(run[2] for run in ROUNDING_MASTERS)
    runs = {}
    for name, model in models.items():
        u = np.tile(records[name], (steps // len(records[name]) + 1, 1))[:steps]
        runs[name] = u, model.simulate(u)
    return runs


@pytest.mark.parametrize("master_kind, start, steps", ROUNDING_MASTERS)
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", UNITS)
def test_a_master_s_rounding_of_its_time_never_drops_an_internal_step(
        master, long_runs, name, version, master_kind, start, steps):
    """Every call of 5 ms runs exactly one internal step, whatever the master's rounding of
    ``t``: after call k the outputs are the reference's ``y_k`` bit for bit. The master's ``t``
    itself drifts from ``t0 + k h`` (asserted: by more than the 1e-9 of a step that counting
    grid points by ``t`` allowed, which ran no internal step in the call where it fell short)."""
    u, reference = long_runs[name]
    unit = master(name, version)
    unit.initialize(start_time=start)
    t, worst_short = start, 0.0
    for k in range(steps):
        unit.set_inputs(u[k])
        if master_kind == "t += h":
            h, following = H, t + H
        else:
            following = start + (k + 1) * H
            h = following - t
        unit.do_step(t, h)
        t = following
        worst_short = max(worst_short, float(Fraction(start) + (k + 1) * Fraction(H)
                                              - Fraction(t)))
        np.testing.assert_array_equal(unit.outputs(), reference[k])
    if master_kind == "t += h":
        assert worst_short > 1e-9 * H


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", UNITS)
def test_a_long_step_equals_the_5_ms_run_of_its_inputs_held(master, models, records, name,
                                                            version):
    model, u = models[name], records[name]
    per_step = 20  # 0.1 s
    points = len(u) // per_step
    held = np.repeat(u[: points * per_step : per_step], per_step, axis=0)
    reference = model.simulate(held)
    unit = master(name, version)
    unit.initialize()
    for i in range(points):
        unit.set_inputs(u[i * per_step])
        unit.do_step(i * 0.1, 0.1)
        np.testing.assert_array_equal(unit.outputs(), reference[(i + 1) * per_step - 1])
    assert not np.array_equal(reference[per_step - 1], reference[2 * per_step - 1])


# ---------------------------------------------------------------------------------------------
# Time follows the master


@pytest.fixture(scope="module")
def drivers(tmp_path_factory):
    folder = tmp_path_factory.mktemp("masters")
    return {2: compile_driver(folder / "bench_driver"),
            3: compile_driver(folder / "fmi3_step_driver", "fmi3_step_driver")}


def run_c_master(drivers, model, version: int, steps: int, *options: str) -> dict:
    """The C master of FMI ``version`` on the unit's binary; its JSON line (every doStep must
    succeed: the drivers exit with status 2 on the first refused call)."""
    unzipped = build(model, version)[1]
    library = platform_library(unzipped, model.identifier, version, windows=False)
    token = read_model_description(str(unzipped)).guid
    done = subprocess.run([str(drivers[version]), str(library), token, str(steps), *options],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def accumulated(start: float, h: float, steps: int) -> float:
    """The master's own time after ``steps`` of ``t += h``."""
    t = start
    for _ in range(steps):
        t += h
    return t


@pytest.mark.parametrize("version", [2, 3])
def test_a_million_steps_of_t_plus_h_from_1e9_s_are_all_accepted(drivers, models, version):
    """At 1e9 s ``t += 0.005`` loses 4.8e-9 s a step against ``t0 + k h``: 4.8 ms over the run,
    a whole internal step, where checking the FMU's own clock refused the master after
    262,138 steps."""
    steps, start = 1_000_000, 1e9
    report = run_c_master(drivers, models["SalientSeat"], version, steps, "--start", "1e9",
                          "--accumulate")
    end = accumulated(start, H, steps)
    assert report["last_time"] == end
    assert start + steps * H - end > 0.9 * H  # the drift this master makes is real
    if version == 3:
        assert report["last_successful_time"] == end


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", UNITS)
def test_masters_at_large_start_times_are_accepted_either_way(drivers, models, name, version):
    """At 1e11 s (ulp 1.5e-5 s) ``t += h`` drifts a quarter step in 256 steps; ``t0 + k h``
    is off the FMU's sums by an ulp: both must pass, with 3.3 ms steps too, every step
    accepted up to the master's own end time."""
    steps, start = 2000, 1e11
    for h, accumulate in ((H, True), (H, False), (0.0033, True)):
        options = ("--step", repr(h)) + (("--accumulate",) if accumulate else ())
        report = run_c_master(drivers, models[name], version, steps, "--start", "1e11",
                              *options)
        end = accumulated(start, h, steps) if accumulate else (start + (steps - 1) * h) + h
        assert report["steps"] == steps and report["last_time"] == end
        if accumulate:  # the drift this master makes is real: more than a step
            assert abs(end - (start + steps * h)) > h
        if version == 3:
            assert report["last_successful_time"] == end


@pytest.mark.parametrize("version", [2, 3])
def test_a_point_that_misses_the_end_of_the_previous_step_is_refused(master, version):
    unit = master("ExcavatorPlant", version)
    unit.initialize(start_time=1e9)
    unit.do_step(1e9, 0.0033)
    before = unit.outputs()
    unit.refused(unit.do_step, 1e9 + 0.0033 + 1e-4, 0.0033, match="but the FMU is at")
    unit.refused(unit.do_step, 1e9, 0.0033, match="the end of the previous communication step")
    unit.do_step(1e9 + 0.0033, 0.0077)  # the expected point still works: grid points 1 and 2
    assert not np.array_equal(unit.outputs(), before)  # y_2 (y_1 is the start's, y_0)


# ---------------------------------------------------------------------------------------------
# Stop time, largest step, early return


@pytest.mark.parametrize("start", [0.0, 1.7e9])
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", UNITS)
def test_a_step_past_the_stop_time_is_an_error(master, name, version, start):
    """At any start time (1.7e9 s: a master on Unix time) the stop time is kept to the time
    tolerance, 1e-14 of it (17 µs there), not a share of the time itself (1.7 s there once)."""
    unit = master(name, version)
    unit.initialize(start_time=start, stop_time=start + 0.02)
    t = start
    for _ in range(4):  # t += h lands on the stop time within its rounding: allowed
        unit.do_step(t, H)
        t += H
    before = unit.outputs()
    unit.refused(unit.do_step, t, H, match="past stopTime")
    np.testing.assert_array_equal(unit.outputs(), before)
    unit.refused(unit.do_step, t, 1e-6 + 1e-14 * start, match="past stopTime")


@pytest.mark.parametrize("version", [2, 3])
def test_a_state_saved_after_a_point_met_from_below_restores(master, version):
    """A master may meet the end of the previous step from just below it (within the
    tolerance) with a zero-length step; the state the FMU then saves is one it restores from
    its serialized bytes, and the run goes on from it as it would have without the restore."""
    units = [master("SalientSeat", version) for _ in range(2)]
    back = 1000.0 + H - 1e-11
    for unit in units:
        unit.initialize(start_time=1000.0)
        unit.do_step(1000.0, H)
        unit.do_step(back, 0.0)
    restored = units[1].fmu
    blob = restored.serializeFMUState(restored.getFMUState())
    restored.setFMUState(restored.deserializeFMUState(blob))
    t = back
    for _ in range(3):
        for unit in units:
            unit.do_step(t, H)
        t += H
    np.testing.assert_array_equal(units[1].outputs(), units[0].outputs())


@pytest.mark.parametrize("version", [2, 3])
def test_a_stop_time_before_the_start_time_is_refused(master, version):
    unit = master("SalientSeat", version)
    with pytest.raises(FMICallException):
        unit.initialize(start_time=5.0, stop_time=4.0)
    assert "stopTime = 4 s is before startTime = 5 s" in unit.last_error()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", UNITS)
def test_a_step_beyond_the_largest_is_refused_and_changes_nothing(master, name, version):
    unit = master(name, version)
    unit.initialize()
    before = unit.outputs()
    unit.refused(unit.do_step, 0.0, MAX_COMMUNICATION_STEP + H,
                 match=f"largest step this FMU takes in one call, {MAX_COMMUNICATION_STEP:g} s")
    np.testing.assert_array_equal(unit.outputs(), before)
    unit.do_step(0.0, H)  # time did not move


def test_fmi3_never_returns_early_even_when_allowed(master, models):
    root = read_model_description(str(build(models["SalientSeat"], 3)[1]))
    assert root.coSimulation.mightReturnEarlyFromDoStep is False
    unit = master("SalientSeat", 3, early_return_allowed=True)
    unit.initialize()
    event, terminate, early, last = unit.do_step(0.0, 0.0333)
    assert (event, terminate, early) == (False, False, False)
    assert last == 0.0333


# ---------------------------------------------------------------------------------------------
# Stale input counts communication points


LONG = 0.505  # 101 internal steps: longer than stale_time (0.5 s)


@pytest.mark.parametrize("version", [2, 3])
def test_inputs_held_over_long_steps_are_not_stale(master, models, machine, version):
    seat = models["SalientSeat"]
    u = grid_record(seat, machine, 12 * LONG)
    status_at = [v.name for v in seat.outputs].index("status")
    unit = master("SalientSeat", version)
    unit.initialize()
    status = []
    for i in range(11):
        unit.set_inputs(u[101 * i])
        unit.do_step(i * LONG, LONG)
        status.append(int(unit.outputs()[status_at]))
    assert not [s for s in status if s & (STATUS_STALE | STATUS_FADING)], status


@pytest.mark.parametrize("version", [2, 3])
def test_inputs_frozen_across_long_steps_are_stale_at_the_second_point(master, models, records,
                                                                       version):
    """Bit-identical at two points 0.505 s apart: 0.505 s >= stale_time."""
    seat = models["SalientSeat"]
    status_at = [v.name for v in seat.outputs].index("status")
    unit = master("SalientSeat", version)
    unit.initialize()
    stale = []
    for i in range(4):
        unit.set_inputs(records["SalientSeat"][0])
        unit.do_step(i * LONG, LONG)
        stale.append(bool(int(unit.outputs()[status_at]) & STATUS_STALE))
    assert stale == [False, True, True, True]


@pytest.mark.parametrize("name", UNITS)
def test_fmi3_time_is_read_as_float64_and_named_in_any_other_call(master, name):
    """FMI 3.0's ``time`` (the value reference after the table) is the end of the last step;
    read with another type, or set, the error names it as the variable it is."""
    unit = master(name, 3)
    unit.initialize(start_time=2.5)
    unit.do_step(2.5, 0.0123)
    vr = len(unit.model.variables)
    assert unit.fmu.getFloat64([vr]) == [2.5 + 0.0123]
    for call in (unit.fmu.getInt32, unit.fmu.getBoolean, unit.fmu.getInt64):
        unit.refused(call, [vr], match=f"'time' (value reference {vr}) is of type Float64, not")
    unit.refused(unit.fmu.setFloat64, [vr], [1.0], match="is the independent variable and cannot")
