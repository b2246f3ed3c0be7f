"""``salient-seat run``: one scenario (or a recorded log) through the seat unit, written as a run
directory (``signals.parquet``, ``events.csv``, ``run.json``)."""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_DESIGN = "selective_ext"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="co-simulate a scenario (driver → plant → SalientSeat) or replay a recorded log",
        description="Run a scenario (a name from scenarios/ or a TOML path) or, with --log, a"
        " recorded CSV/Parquet log in place of the plant, through the SalientSeat unit with a"
        " design, and write a run directory. The FMUs come from the build cache (built there"
        " when missing); dist/ is left alone.",
    )
    p.add_argument("scenario", nargs="?", help="scenario name or file (omit with --log)")
    p.add_argument("--log", type=Path,
                   help="recorded log (CSV/Parquet: t, q1…qn, F_x, F_y, omega_seat)")
    p.add_argument("--machine", type=Path, default=None,
                   help="machine file: the machine of the --log, or the machine a scenario runs"
                   " on in place of the one it names (default: the scenario's; for --log the"
                   " shipped SK135SR-5)")
    p.add_argument("--design", default=DEFAULT_DESIGN, help="design name (default %(default)s)")
    p.add_argument("--designs", type=Path, default=None,
                   help="designs file (default: scenarios/designs.toml)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PARAM=VALUE",
                   help="override a SalientSeat parameter by its FMU name (repeatable)")
    p.add_argument("--backend", choices=("fmu", "direct"), default="fmu",
                   help="fmu: the FMUs' binaries through fmpy (default; for --log the"
                   " SalientSeat FMU alone); direct: the same functions compiled in process")
    p.add_argument("--fmi-version", type=int, default=None, metavar="VERSION",
                   help="FMI version of the FMUs the fmu backend runs, 2 or 3 (default 2; both"
                   " give the same signals)")
    p.add_argument("--out", type=Path, help="run directory (default reports/runs/NAME-DESIGN)")
    p.set_defaults(func=run)


def execute(args: argparse.Namespace):
    """Check what the arguments ask for (inputs and destination), then run it; returns the run
    and the run directory to write it to."""
    from harness.designs import DEFAULT_DESIGNS, parsed_assignments, select_design
    from harness.errors import OptionError
    from harness.logs import read_log
    from harness.runs import check_destination
    from harness.scenario import load_scenario
    from harness.simulation.runner import fmi_version_of, run_recorded_log, run_scenario
    from models.fmu.registry import unit_model
    from models.machine import DEFAULT_MACHINE, load_machine

    if (args.scenario is None) == (args.log is None):
        raise OptionError("give either a SCENARIO or --log FILE")
    if args.out is not None:
        check_destination(args.out)  # a refused --out costs nothing: checked first
    fmi_version_of(args.backend, args.fmi_version)
    overrides = parsed_assignments(args.overrides)
    designs_file = args.designs or DEFAULT_DESIGNS
    if args.log is not None:
        machine = load_machine(args.machine or DEFAULT_MACHINE)
        design = select_design(unit_model("SalientSeat", machine), args.design, designs_file)
        record = read_log(args.log, machine.n)
        out = check_destination(args.out or default_out(args.log.stem, args.design))
        result = run_recorded_log(record, str(args.log), machine, design, overrides,
                                  args.backend, fmi_version=args.fmi_version)
    else:
        machine = load_machine(args.machine) if args.machine is not None else None
        scenario = load_scenario(args.scenario, machine)
        design = select_design(unit_model("SalientSeat", scenario.machine), args.design,
                               designs_file)
        out = check_destination(args.out or default_out(scenario.name, args.design))
        result = run_scenario(scenario, design, overrides, args.backend,
                              fmi_version=args.fmi_version)
    return result, out


def default_out(name: str, design: str) -> Path:
    """``reports/runs/<scenario or log>-<design>``."""
    return Path("reports") / "runs" / f"{name}-{design}"


def run(args: argparse.Namespace) -> int:
    from harness.runs import write_run

    result, out = execute(args)
    write_run(result, out)
    events = ", ".join(f"{r.kind} {r.t_start:g}–{r.t_end:g} s"
                       for r in result.events.itertuples()) or "none"
    print(f"wrote {out}: {len(result.signals)} samples ({result.meta['backend']} backend,"
          f" {result.meta['wall_time_s']} s); events: {events}")
    for note in result.meta.get("log_notes", []):
        print(f"  log: {note}")
    for note in result.meta.get("plant_notes", []):
        print(f"  plant: {note}")
    return 0
