"""``salient-seat main``: today's most complete end-to-end run with its defaults.

1. Build (or reuse from the build cache) SalientSeat.fmu and ExcavatorPlant.fmu for the
   scenario's machine.
2. Co-simulate the default scenario (``paper_cycle``) with the paper's design
   (``selective_ext``): scenario driver → ExcavatorPlant.fmu → SalientSeat.fmu through fmpy
   (FMI 2.0, or 3.0 with ``--fmi-version 3``), written as the run directory ``OUT/run`` (the
   same run and ``run.json`` as ``run``'s).
3. Decompose the recorded signals (the paper's offline conditioning) into every torque
   component (``OUT/decomposition.parquet``), and score and report the run (``OUT/report``:
   figures, metrics, the study's numbers beside ours), and print that table
   (``harness.report.study.STUDY``, the report's ``study.csv``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_SCENARIO = "paper_cycle"
DEFAULT_DESIGN = "selective_ext"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("main", help="the main end-to-end job: build the FMUs, co-simulate the"
                       " default scenario, decompose, score and report")
    p.add_argument("--scenario", default=DEFAULT_SCENARIO, help="scenario (default %(default)s)")
    p.add_argument("--design", default=DEFAULT_DESIGN, help="design (default %(default)s)")
    p.add_argument("--fmi-version", type=int, default=None, metavar="VERSION",
                   help="FMI version of the FMUs, 2 or 3 (default 2; both give the same run)")
    p.add_argument("--out", type=Path, default=Path("reports/main"), help="output folder")
    p.set_defaults(func=run)


#: What ``main`` writes into its folder (besides its mark).
MAIN_ENTRIES = frozenset({"run", "decomposition.parquet", "report"})


def _unmarked_main_folder(folder: Path) -> bool:
    """True for a folder ``main`` wrote before it marked its folders: its ``run`` a run's."""
    from harness.runs import is_run_directory

    return is_run_directory(folder / "run")


def check_destinations(out: Path) -> None:
    """Refuse, before anything runs, an ``--out`` main may not write: a file, a folder it did
    not write (or holding more than it writes), one it cannot write in, or a run, table or
    report in it that may not be replaced."""
    from harness.publish import check_file_destination, check_folder_destination, check_owned_folder
    from harness.report.run_report import check_report_destination
    from harness.runs import check_destination

    check_owned_folder(out, "--out", "main", MAIN_ENTRIES, _unmarked_main_folder)
    check_folder_destination(out, "--out")
    check_destination(out / "run")
    check_file_destination(out / "decomposition.parquet", "--out")
    check_report_destination(out / "report")


def run(args: argparse.Namespace) -> int:
    import pandas as pd

    from harness.decomposition_table import decomposition_table
    from harness.designs import DEFAULT_DESIGNS, select_design
    from harness.publish import mark_folder, publish_folder
    from harness.report.run_report import build_report
    from harness.runs import write_run
    from harness.scenario import load_scenario
    from harness.signals import seat_input_columns, write_table
    from harness.simulation.runner import fmi_version_of, run_scenario
    from models.fmu.registry import unit_model

    check_destinations(args.out)
    fmi_version_of("fmu", args.fmi_version)
    scenario = load_scenario(args.scenario)
    machine = scenario.machine
    design = select_design(unit_model("SalientSeat", machine), args.design, DEFAULT_DESIGNS)
    result = run_scenario(scenario, design, backend="fmu", fmi_version=args.fmi_version)
    events = ", ".join(f"{r.kind} {r.t_start:g}–{r.t_end:g} s"
                       for r in result.events.itertuples())
    print(f"co-simulated {scenario.name} with {design.name} (FMI {result.meta['fmi_version']}.0"
          " FMUs from the build cache):"
          f" {len(result.signals)} samples; events from the plant: {events or 'none'}")
    inputs = result.signals[["t", *seat_input_columns(machine.n)[:-1]]]
    table = decomposition_table(machine, inputs, f"{args.out / 'run'}/signals.parquet")

    def fill(folder: Path) -> None:
        """The whole folder, written beside ``--out`` and swapped in at once, so an
        interruption leaves the earlier main's folder or none, never a new run beside an old
        report."""
        mark_folder(folder, "main")
        write_run(result, folder / "run")
        write_table(table, folder / "decomposition.parquet")
        build_report(folder / "run", folder / "report")

    publish_folder(args.out, fill)
    report = args.out / "report" / "report.md"
    print(f"decomposition: {args.out / 'decomposition.parquet'} ({len(table)} samples x"
          f" {table.shape[1]} columns)")
    study = pd.read_csv(report.parent / "study.csv", keep_default_na=False)
    print("this run beside the study:")
    for label, ours, theirs in study.itertuples(index=False):
        print(f"  {label}: {ours}" + (f" (study: {theirs})" if theirs else ""))
    print(f"report: {report}")
    return 0
