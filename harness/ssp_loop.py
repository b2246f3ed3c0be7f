"""The harness's co-simulation loop as an SSP system: ExcavatorPlant → SalientSeat.

The same connections as the fmpy master (:mod:`harness.simulation.fmpy_master`): the plant's
sensor outputs ``q1 … qn``, ``F_x``, ``F_y``, ``omega_seat`` feed the seat unit's inputs
``q[1] … q[n]``, ``F_x``, ``F_y``, ``omega_seat``; the operator's valve commands ``u[2] … u[n]``
are the system's inputs, the seat command (``seat_alpha``, ``seat_omega``, ``seat_theta``,
``status``) its outputs. Parameter sets: the machine (both units' machine parameters but the
ground under the tracks), the scenario (the plant's soil, noise, seed, start pose and the
site's ground under the tracks, ``k_b`` and ``c_b``) and one per design.

Bindings: the plant gets the scenario's set, then the machine's; the seat gets the default
design's, then the machine's. The sets share no parameter, so the order does not change the
result where all bindings are applied; libcosim applies only each component's first binding
(its SSP loader's default parameter set), and the machine's values are the FMUs' start values
anyway, so it runs the same system. The ground is left out of the machine's set because the
plant stands on the site's (the scenario's) while the seat unit is told the machine file's,
its start values.
"""

from __future__ import annotations

from pathlib import Path

from harness.designs import Design
from harness.scenario import BASE_FIELDS, Scenario
from harness.signals import seat_input_columns
from models.fmu.registry import unit_model
from models.fmu.ssp import Link, ParameterSet, SspComponent, SspSystem, SystemConnector
from models.machine import Machine
from models.machine_parameters import GROUPS, machine_variables
from models.sampling import STEP_SIZE

NAME = "SalientSeatLoop"
PLANT, SEAT = "ExcavatorPlant", "SalientSeat"
#: The seat unit's outputs that are the system's outputs: the seat command and its status.
SYSTEM_OUTPUTS = ("seat_alpha", "seat_omega", "seat_theta", "status")


def machine_set(machine: Machine) -> ParameterSet:
    """Both units' machine parameters at the machine's values, the ground under the tracks
    left to the scenario's set."""
    values = {v.name: v.start for v in machine_variables(machine, GROUPS)
              if v.name not in BASE_FIELDS}
    return ParameterSet("machine", values,
                        f"machine parameters of {machine.name} ({Path(machine.source).name});"
                        " the ground under the tracks is the scenario's")


def scenario_set(scenario: Scenario) -> ParameterSet:
    return ParameterSet(f"scenario_{scenario.name}", scenario.plant_overrides(),
                        f"ExcavatorPlant settings of scenario {scenario.name}: soil, sensor"
                        " noise, seed, start pose, payload and the site's ground under the"
                        " tracks")


def design_set(design: Design) -> ParameterSet:
    return ParameterSet(f"design_{design.name}", dict(design.parameters),
                        design.description or f"SalientSeat design {design.name}")


def loop_system(scenario: Scenario, designs: dict[str, Design], default_design: str,
                plant_fmu: Path, seat_fmu: Path) -> SspSystem:
    """The SSP system of the loop for ``scenario``'s machine (module docstring)."""
    machine = scenario.machine
    plant = unit_model(PLANT, machine)
    seat = unit_model(SEAT, machine)
    if default_design not in designs:
        raise KeyError(f"no design named '{default_design}' (have: {', '.join(designs)})")
    machine_parameters = machine_set(machine)
    scenario_parameters = scenario_set(scenario)
    design_sets = [design_set(d) for d in designs.values()]
    links = [Link(PLANT, source, SEAT, target.name)
             for source, target in zip(seat_input_columns(machine.n), seat.inputs, strict=True)]
    links += [Link(None, v.name, PLANT, v.name) for v in plant.inputs]
    links += [Link(SEAT, name, None, name) for name in SYSTEM_OUTPUTS]
    outputs = {v.name: v for v in seat.outputs}
    connectors = [SystemConnector(v.name, "input", v) for v in plant.inputs]
    connectors += [SystemConnector(name, "output", outputs[name]) for name in SYSTEM_OUTPUTS]
    return SspSystem(
        name=NAME,
        description=f"{PLANT} driven by the operator's valve commands, its sensors feeding"
        f" {SEAT}; design '{default_design}', scenario '{scenario.name}'",
        components=(
            SspComponent(PLANT, plant, plant_fmu, (scenario_parameters.name,
                                                   machine_parameters.name)),
            SspComponent(SEAT, seat, seat_fmu, (f"design_{default_design}",
                                                machine_parameters.name)),
        ),
        links=tuple(links),
        parameter_sets=(machine_parameters, scenario_parameters, *design_sets),
        stop_time=scenario.duration,
        step_size=STEP_SIZE,
        connectors=tuple(connectors),
        units=plant.units | seat.units,
    )
