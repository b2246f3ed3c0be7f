"""``salient-seat bench``: every scenario × design (× variation) at one conditioning, ranked on
the feel of the soil kept against the load removed."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from harness.commands import positive_int
from harness.designs import DEFAULT_DESIGNS
from harness.errors import SweepError
from models.conditioning.sizing import BENCH_CONDITIONING as DEFAULT_CONDITIONING

if TYPE_CHECKING:
    from harness.studies.bench import Case, Value
    from models.fmu.step_model import StepModel


#: What a variation may set, as ``--grid``/``--range`` help names it: a key, or ``GROUP.FIELD``
#: for every field of a table. The keys themselves are
#: :func:`harness.studies.bench.variation_keys`, which loads the scenario checker, too heavy for
#: ``--help``; a test holds the two equal.
VARIATION_FAMILIES = ("seed", "soil.FIELD", "noise.FIELD", "base.k_b", "base.c_b")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench",
        help="benchmark seat-filter designs over scenarios (and parameter variations)",
        description="Run every scenario × design × variation with every design at the same"
        " online conditioning, score each case against the plant's soil-caused seat motion,"
        " rank designs on feel kept against load removed (relative to the naive design), and"
        " write a table, a summary, per-case figures, a Pareto figure and a report. Finished"
        " cases are kept in OUT/cases and skipped on a re-run.",
    )
    p.add_argument("scenarios", nargs="+", help="scenario names or files")
    p.add_argument("--designs", type=Path, default=DEFAULT_DESIGNS, help="designs file")
    p.add_argument("--design", action="append", default=[],
                   help="only these designs (repeatable; naive is always added)")
    p.add_argument("--conditioning", action="append", default=[], metavar="PASS:STOP",
                   help="online conditioning edges (Hz) every design runs at, replacing the"
                   " designs' own; repeat for a second setting, ranked separately (default"
                   f" {DEFAULT_CONDITIONING[0]:g}:{DEFAULT_CONDITIONING[1]:g}; the paper's is"
                   " 1:3)")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="vary a scenario parameter over values: "
                   + ", ".join(VARIATION_FAMILIES))
    p.add_argument("--sample", type=positive_int, default=0, metavar="N",
                   help="draw N random variations from the --range options")
    p.add_argument("--range", dest="ranges", action="append", default=[],
                   metavar="KEY=LO:HI",
                   help="range of a parameter for --sample (LO < HI; the keys of --grid)")
    p.add_argument("--sample-seed", type=int, default=0, help="seed of the random sample")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="local processes (default: cores)")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--scheduler", help="Dask scheduler address for --executor dask")
    p.add_argument("--backend", choices=("direct", "fmu"), default="direct")
    p.add_argument("--out", type=Path, default=Path("reports/bench"), help="output folder")
    p.set_defaults(func=run)


def _number(text: str) -> Value:
    """An integer when the text is one (a seed must be), else a float."""
    try:
        return int(text)
    except ValueError:
        return float(text)


def _axes(items: list[str]) -> dict[str, list[Value]]:
    axes = {}
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not values:
            raise SweepError(f"--grid {item}: expected KEY=V1,V2,...")
        if key in axes:
            raise SweepError(f"--grid {item}: '{key}' is already varied by an earlier --grid;"
                             f" give all its values in one, --grid {key}=V1,V2,...")
        try:
            axes[key] = [_number(v) for v in values.split(",")]
        except ValueError as exc:
            raise SweepError(f"--grid {item}: values must be numbers") from exc
    return axes


def _ranges(items: list[str]) -> dict[str, tuple[float, float]]:
    out = {}
    for item in items:
        key, sep, span = item.partition("=")
        lo, colon, hi = span.partition(":")
        try:
            if not sep or not colon:
                raise ValueError
            low, high = float(lo), float(hi)
        except ValueError as exc:
            raise SweepError(f"--range {item}: expected KEY=LO:HI with numbers") from exc
        if not low < high:
            raise SweepError(f"--range {item}: expected LO < HI, got LO = {low:g}, HI = {high:g}")
        out[key] = (low, high)
    return out


def _conditionings(items: list[str], unit: StepModel) -> list[tuple[float, float]]:
    from harness.studies.bench import parsed_conditioning

    if not items:
        return [DEFAULT_CONDITIONING]
    return list(dict.fromkeys(parsed_conditioning(item, unit) for item in items))


def cases_of(args: argparse.Namespace) -> list[Case]:
    """The sweep's cases from the arguments (validated before anything runs)."""
    from harness.designs import load_designs, unknown_design
    from harness.scenario import load_scenario, scenario_name
    from harness.studies.bench import (
        NAIVE,
        Case,
        check_designs,
        grid,
        random_sample,
        varied_scenario,
    )
    from models.fmu.registry import unit_model

    names = list(dict.fromkeys(scenario_name(name) for name in args.scenarios))
    scenarios = {name: load_scenario(name) for name in names}
    unit = unit_model("SalientSeat", next(iter(scenarios.values())).machine)
    designs = load_designs(unit, args.designs)
    chosen = args.design or list(designs)
    unknown = [d for d in chosen if d not in designs]
    if unknown:
        raise unknown_design(args.designs, unknown[0], designs)
    chosen = list(dict.fromkeys([NAIVE, *chosen]))
    conditionings = _conditionings(args.conditioning, unit)
    check_designs(scenarios, args.designs, chosen, conditionings)
    variations = grid(_axes(args.grid))
    if args.sample:
        ranges = _ranges(args.ranges)
        if not ranges:
            raise SweepError("--sample needs at least one --range KEY=LO:HI")
        variations = [g + s for g in variations
                      for s in random_sample(ranges, args.sample, args.sample_seed)]
    elif args.ranges:
        raise SweepError("--range is used with --sample N (how many variations to draw)")
    for name in names:
        for variation in variations:
            varied_scenario(name, variation)  # the scenario checker, before any run
    return [Case(name, design, variation, args.backend, edges)
            for edges in conditionings for name in names
            for variation in variations for design in chosen]


def run(args: argparse.Namespace) -> int:
    import pandas as pd

    from harness.report.bench_report import check_bench_report_destination, write_bench_outputs
    from harness.studies.bench import run_sweep

    check_bench_report_destination(args.out, "--out")
    cases = cases_of(args)

    def progress(done: int, total: int) -> None:
        print(f"\r[bench] {done}/{total} cases", end="" if done < total else "\n",
              file=sys.stderr, flush=True)

    table = run_sweep(cases, args.out, args.designs, args.workers, args.executor,
                      args.scheduler, progress=progress)
    summary = write_bench_outputs(table, args.out)
    failed = int((table["status"] != "ok").sum())
    print(f"wrote {args.out}: {len(table)} cases ({failed} failed); report"
          f" {args.out / 'bench.md'}")
    for conditioning, rows in summary.groupby("conditioning", sort=False):
        print(f"ranking at conditioning {conditioning}:")
        for row in rows.itertuples():
            place = "-" if pd.isna(row.rank) else f"{row.rank}."
            front = f"front {row.pareto_front}" if row.keeps_feel else row.standing
            print(f"  {place} {row.design}: feel kept {row.feel_kept:.3f} (soil lag"
                  f" {row.soil_lag:.3f} s, gain {row.soil_gain:.2f}), load removed"
                  f" {row.load_removed:.3f} ({front})")
    if not summary.empty and summary["feel_kept"].isna().all():
        print("  feel not scored: the runs have no true_ddq1_soil (a plant without the"
              " counterfactual twin), or the soil never moved the seat in them")
    return 0

