"""``salient-seat build-ssp``: the plant–seat loop as an SSP 1.0 archive,
``dist/SalientSeatLoop.ssp`` (FMI 2.0 FMUs; :mod:`harness.ssp_loop`, :mod:`models.fmu.ssp`).

The SSP library is imported when the command runs, not when the command line is parsed."""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.commands.build_fmu import DEFAULT_OUT
from harness.commands.run import DEFAULT_DESIGN

DEFAULT_SCENARIO = "paper_cycle"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "build-ssp",
        help="write the plant-seat loop as an SSP 1.0 archive (dist/SalientSeatLoop.ssp)",
        description="Build the FMI 2.0 FMUs if needed and write <out>/SalientSeatLoop.ssp:"
        " ExcavatorPlant and SalientSeat with every connection the harness makes, the valve"
        " commands u[j] as the system's inputs, the seat command as its outputs, one parameter"
        " set per design, one for the machine and one for the scenario, checked against the"
        " SSP 1.0 schema. The archive also holds a variant of the same system without"
        " system-level connectors, for engines that read only connections between components"
        " (libcosim).",
    )
    p.add_argument("--machine", type=Path,
                   help="machine file (TOML; default: the scenario's machine)")
    p.add_argument("--scenario", default=DEFAULT_SCENARIO,
                   help="scenario whose plant settings and duration the system takes"
                   " (default %(default)s)")
    p.add_argument("--designs", type=Path, default=None,
                   help="designs file (default: the shipped scenarios/designs.toml)")
    p.add_argument("--design", default=DEFAULT_DESIGN,
                   help="design bound to SalientSeat (default %(default)s)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT,
                   help="folder for the archive (default: dist in the current folder)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from harness.designs import DEFAULT_DESIGNS, load_designs, select_design
    from harness.publish import check_file_destination, check_folder_destination
    from harness.scenario import load_scenario
    from harness.ssp_loop import NAME, SEAT, loop_system
    from models.fmu.build import ensure_fmu
    from models.fmu.registry import unit_model
    from models.fmu.ssp import write_ssp
    from models.machine import load_machine

    check_folder_destination(args.out, "--out")
    target = check_file_destination(args.out / f"{NAME}.ssp", "--out")
    machine = load_machine(args.machine) if args.machine is not None else None
    scenario = load_scenario(args.scenario, machine)
    machine = scenario.machine
    designs_file = args.designs or DEFAULT_DESIGNS
    seat = unit_model(SEAT, machine)
    select_design(seat, args.design, designs_file)
    designs = load_designs(seat, designs_file)
    fmus = {name: ensure_fmu(unit_model(name, machine)) for name in ("ExcavatorPlant", SEAT)}
    system = loop_system(scenario, designs, args.design, fmus["ExcavatorPlant"], fmus[SEAT])
    path = write_ssp(system, target)
    print(f"{path}: {len(system.components)} FMUs, {len(system.links)} connections,"
          f" {len(system.parameter_sets)} parameter sets ({len(designs)} designs); valid"
          " against the SSP 1.0 schema")
    return 0
