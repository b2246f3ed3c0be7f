"""``salient-seat build-ssp``: the loop as an SSP 1.0 archive, valid against the schema, run in
libcosim and in fmpy's SSP master on the paper scenario's recorded valve commands, compared
with the harness's own (direct-backend) run.

Both engines step every component, then move values along the connections (Jacobi); the
harness steps the plant, then feeds its new outputs to the seat (Gauss–Seidel). So in both
engines the seat sees the plant's outputs one 5 ms step late, and its command is the harness's
one step later. Each engine's run is first checked exactly against the Python references fed
the engine's own schedule (which also proves the wiring and the parameter bindings), then
against the harness:

- libcosim (``ComponentsOnly.ssd``: its parser reads only connections between components; the
  valve commands are set on the plant's inputs): the plant's outputs equal the harness's, and
  the seat command equals the harness's one step earlier within 5e-8 (measured 1.4e-8: the
  engine's seat also sees the plant's start output as its first sample, and the unit's blend of
  the inclinometer with the integrated IMU rate, 2 s, remembers that sample's noise);
- fmpy's ``simulate_ssp`` (``SystemStructure.ssd``; the first 12 s of the record, the dig
  included: its master makes a Python call per connector and step): it also moves the system's
  inputs to the plant after the step, and starts every connector at 0, so the test gives the input
  of time t the command of t + h (the plant then gets the recorded command of every step but the
  first, which is 0 in the record anyway: the plant's outputs are the harness's, measured
  identical), and the seat's first step sees all-zero inputs (an out-of-range q[3]: status 2 for
  one step). That one sample is the whole difference from the harness: the seat's reference fed
  the engine's schedule with the plant's first outputs in place of the zeros equals the harness
  one step earlier within 5e-8 (measured 1.4e-8, the extra first sample as in the libcosim
  loop). The zero sample itself starts a transient of the seat's filters (the step from F = 0 to
  the plant's first force estimate, about (346, -569) N with the scenario's force bias, drives
  the bucket-force source): up to 2.7e-3 rad/s² (of a 0.14 rad/s² range) in the first 2 s, at
  most a hundredth of that after them (measured 1/200), and after 2 s below 0.5 % of each
  command's range (measured 0.009 %, 0.07 % and 0.28 % for alpha, omega and theta: the base
  pitch's 2 s blend of the inclinometer and the IMU remembers the zero sample, and the dig at
  8–9 s stirs that memory again before it fades).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from harness import cli
from harness.designs import load_designs
from harness.scenario import load_scenario
from harness.ssp_loop import NAME, PLANT, SEAT, loop_system
from models.fmu.registry import unit_model
from models.fmu.ssp import COMPONENTS_ONLY_SSD, DEFAULT_SSD, schema_errors, write_ssp
from models.machine import load_machine
from models.sampling import STEP_SIZE
from tests.helpers.fmu_support import assert_matches, vrs
from tests.helpers.machines import write_site_scenario
from tests.helpers.paper_run import SCENARIO, paper_run, seat_inputs, valve_commands

COMMAND = ("seat_alpha", "seat_omega", "seat_theta")
SENSORS = ("q1", "q2", "q3", "q4", "F_x", "F_y", "omega_seat")
#: Seconds of the record run through fmpy's SSP master (the dig at 8–9 s included).
FMPY_SECONDS = 12.0


@pytest.fixture(scope="module")
def units():
    machine = load_machine()
    return unit_model(PLANT, machine), unit_model(SEAT, machine)


@pytest.fixture(scope="module")
def ssp(default_fmus, units, tmp_path_factory) -> Path:
    scenario = load_scenario(SCENARIO)
    designs = load_designs(units[1])
    system = loop_system(scenario, designs, paper_run().meta["design"].name,
                         default_fmus[PLANT], default_fmus[SEAT])
    return write_ssp(system, tmp_path_factory.mktemp("ssp") / f"{NAME}.ssp")


def test_archive_conforms_to_the_ssp_schema_and_holds_every_design(ssp, units):
    from fmpy.ssp.ssd import read_ssd, read_ssv

    assert schema_errors(ssp) == []
    ssd = read_ssd(str(ssp))  # fmpy validates against its own copy of the SSP 1.0 schema
    with zipfile.ZipFile(ssp) as archive:
        names = set(archive.namelist())
    assert {DEFAULT_SSD, COMPONENTS_ONLY_SSD, f"resources/{PLANT}.fmu",
            f"resources/{SEAT}.fmu"} <= names
    connections = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
                   for c in ssd.system.connections}
    seat_in = [v.name for v in units[1].inputs]
    assert {(PLANT, a, SEAT, b) for a, b in zip(SENSORS, seat_in, strict=True)} <= connections
    assert {(None, f"u[{j}]", PLANT, f"u[{j}]") for j in (2, 3, 4)} <= connections
    assert len(connections) == len(SENSORS) + 3 + 4
    for design in load_designs(units[1]).values():
        stored = read_ssv(str(ssp), resource=f"resources/design_{design.name}.ssv")
        values = {p.name: float(p.value in ("true", "1") if p.type == "Boolean" else p.value)
                  for p in stored.parameters}
        assert values == design.parameters
    by_name = {c.name: c for c in ssd.system.elements}
    assert by_name[SEAT].parameterBindings[0].source == "resources/design_selective_ext.ssv"
    units_used = {v.unit for m in units for v in m.inputs + m.outputs if v.unit}
    assert {u.name for u in ssd.units} == units_used


def test_libcosim_runs_the_loop_like_the_harness(ssp, units, tmp_path):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    plant, seat = units
    with zipfile.ZipFile(ssp) as archive:
        archive.extractall(tmp_path)
    log_output_level(CosimLogLevel.ERROR)  # it warns of machine parameters a unit lacks
    execution = CosimExecution.from_ssp_file(str(tmp_path / COMPONENTS_ONLY_SSD))
    p_index = execution.slave_index_from_instance_name(PLANT)
    s_index = execution.slave_index_from_instance_name(SEAT)
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    run = paper_run()
    u = valve_commands(run)
    command_vr, sensor_vr = vrs(plant, [v.name for v in plant.inputs]), vrs(plant, SENSORS)
    seat_in_vr, command_out_vr = vrs(seat, [v.name for v in seat.inputs]), vrs(seat, COMMAND)
    sensors, seen, command = [], [], []
    for row in u:
        assert override.slave_real_values(p_index, command_vr, list(row))
        assert execution.step(1)
        sensors.append(observer.last_real_values(p_index, sensor_vr))
        seen.append(observer.last_real_values(s_index, seat_in_vr))
        command.append(observer.last_real_values(s_index, command_out_vr))
    sensors, seen, command = map(np.array, (sensors, seen, command))
    assert execution.status().current_time == round(len(u) * STEP_SIZE * 1e9)
    assert_matches(sensors, seat_inputs(run), SENSORS)  # the scenario's set reached the plant
    np.testing.assert_array_equal(seen[1:], sensors[:-1])  # one step late, exactly
    p = seat.parameter_vector(run.meta["design"].parameters)
    assert_matches(command, seat.simulate(seen, p)[:, :3], COMMAND)
    harness = run.signals[list(COMMAND)].to_numpy()
    assert_matches(command[1:], harness[:-1], COMMAND, tol=5e-8)
    assert np.ptp(command[:, 0]) > 0.1


def test_fmpy_ssp_master_runs_the_loop_like_the_harness(ssp, units):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    plant, seat = units
    run = paper_run()
    h = STEP_SIZE
    n = round(FMPY_SECONDS / h)
    u = valve_commands(run)[:n]
    # fmpy's master applies the SSD's bindings only through its parameter_set argument
    bound = ParameterSet(name="bindings")
    models = {PLANT: plant, SEAT: seat}
    for component in read_ssd(str(ssp)).system.elements:
        own = {v.name for v in models[component.name].parameters}
        for binding in component.parameterBindings:
            for parameter in binding.parameterValues[0].parameters:
                if parameter.name in own:
                    named = Parameter(name=f"{component.name}.{parameter.name}")
                    named.type, named.value = parameter.type, parameter.value
                    bound.parameters.append(named)
    inputs = {f"u[{j}]": (lambda t, j=j: u[min(round(t / h) + 1, n - 1), j - 2])
              for j in range(2, 5)}
    result = simulate_ssp(str(ssp), stop_time=n * h, step_size=h, parameter_set=bound,
                          input=inputs)
    assert len(result) == n
    sensors = np.column_stack([result[f"{PLANT}.{name}"] for name in SENSORS])
    command = np.column_stack([result[f"{SEAT}.{name}"] for name in COMMAND])
    applied = np.vstack([np.zeros((1, u.shape[1])), u[1:]])
    scenario = load_scenario(SCENARIO)
    y = plant.simulate(applied, plant.parameter_vector(scenario.plant_overrides()))
    names = [v.name for v in plant.outputs]
    assert_matches(sensors, y[:, [names.index(s) for s in SENSORS]], SENSORS)
    seen = np.vstack([np.zeros((1, len(SENSORS))), sensors[:-1]])
    p = seat.parameter_vector(run.meta["design"].parameters)
    assert_matches(command, seat.simulate(seen, p)[:, :3], COMMAND)
    assert result[f"{SEAT}.status"][0] == 2 and not result[f"{SEAT}.status"][1:300].any()
    # the harness's schedule: the same references, the seat's first step fed the plant's
    # first outputs instead of the connectors' initial zeros
    assert not u[0].any()
    assert_matches(sensors, seat_inputs(run)[:n], SENSORS)
    harness = run.signals[list(COMMAND)].to_numpy()[:n]
    in_order = seat.simulate(np.vstack([sensors[:1], sensors[:-1]]), p)[:, :3]
    assert_matches(in_order[1:], harness[:-1], COMMAND, tol=5e-8)
    # so the engine's difference from the harness is the seat's response to that zero sample:
    # large in the first 2 s, small after them, the felt acceleration's a hundredfold smaller
    difference = np.abs(command[1:] - harness[:-1])
    window = round(2.0 / h)
    first, after = difference[:window].max(axis=0), difference[window:].max(axis=0)
    assert first[0] > 1e-3
    assert after[0] <= 0.01 * first[0], (first, after)
    assert (after <= 5e-3 * np.ptp(harness, axis=0)).all(), (after, np.ptp(harness, axis=0))


def test_build_ssp_command_writes_the_archive(tmp_path, capsys):
    assert cli.main(["build-ssp", "--out", str(tmp_path)]) == 0
    assert "valid against the SSP 1.0 schema" in capsys.readouterr().out
    assert schema_errors(tmp_path / f"{NAME}.ssp") == []
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{NAME}.ssp"]  # nothing else
    assert cli.main(["build-ssp", "--out", str(tmp_path), "--design", "nothing"]) == 2
    assert "no design named 'nothing'" in capsys.readouterr().err


def test_a_site_s_ground_reaches_the_plant_and_not_the_seat_in_libcosim(default_fmus, units,
                                                                       tmp_path):
    """A scenario on a site twice as stiff as the machine file's: in the archive the ground is
    the scenario's set's (the plant's) and not the machine's (shared by both units), so an
    engine that applies every binding in order and libcosim, which applies the first, both
    run the plant on the site's ground and the seat on the file's; libcosim's plant at rest
    (valves closed) equals the plant's Python reference on the site's ground, and its seat
    reports the file's ground."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    plant, seat = units
    site = load_scenario(write_site_scenario(tmp_path, 2.0))
    system = loop_system(site, load_designs(seat), "selective_coupled", default_fmus[PLANT],
                         default_fmus[SEAT])
    sets = {s.name: s.values for s in system.parameter_sets}
    assert sets[f"scenario_{site.name}"]["k_b"] == site.ground.k_b
    assert not {"k_b", "c_b"} & set(sets["machine"])
    archive = write_ssp(system, tmp_path / "site" / f"{NAME}.ssp")
    with zipfile.ZipFile(archive) as opened:
        opened.extractall(tmp_path / "site")
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(tmp_path / "site" / COMPONENTS_ONLY_SSD))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    steps = 20
    tilt, k_seen = [], []
    p_index = execution.slave_index_from_instance_name(PLANT)
    s_index = execution.slave_index_from_instance_name(SEAT)
    for _ in range(steps):
        assert execution.step(1)
        tilt.append(observer.last_real_values(p_index, vrs(plant, ["true_q1"]))[0])
        k_seen.append(observer.last_real_values(s_index, vrs(seat, ["k_b_est"]))[0])
    reference = plant.simulate(np.zeros((steps, len(plant.inputs))),
                               plant.parameter_vector(site.plant_overrides()))
    names = [v.name for v in plant.outputs]
    np.testing.assert_array_equal(np.array(tilt), reference[:, names.index("true_q1")])
    assert k_seen == [site.machine.base.k_b] * steps
