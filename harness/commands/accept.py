"""``salient-seat accept``: run the acceptance limits that scenario files carry; exit 1 on any
failed limit, 2 on a configuration error, with a pass/fail table and optional JUnit XML for CI
systems."""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.commands import positive_int
from harness.designs import DEFAULT_DESIGNS
from models.conditioning.sizing import BENCH_PASS_HZ, BENCH_STOP_HZ


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "accept",
        help="acceptance runs: check the scenario files' limits per design",
        description="Run every design named in the scenarios' [acceptance.DESIGN] tables (and"
        " naive, the reference) at the benchmark's conditioning, check each limit, print a"
        " pass/fail table, and exit 1 on any failed limit; a configuration error (unknown"
        " design or score, unreadable file, a named scenario without limits) exits 2 before"
        " anything runs. The scores and limits are listed in harness/README.md (acceptance).",
    )
    p.add_argument("scenarios", nargs="*",
                   help="scenario names or files (default: every shipped scenario with limits)")
    p.add_argument("--designs", type=Path, default=DEFAULT_DESIGNS, help="designs file")
    p.add_argument("--allow-no-limits", action="store_true",
                   help="skip named scenarios that carry no limits (listed) instead of"
                   " refusing them")
    p.add_argument("--conditioning", default=None, metavar="PASS:STOP",
                   help="online conditioning edges (Hz) of every run (default"
                   f" {BENCH_PASS_HZ:g}:{BENCH_STOP_HZ:g})")
    p.add_argument("--junit", type=Path, help="write JUnit XML here")
    p.add_argument("--workers", type=positive_int, default=None, help="local processes")
    p.add_argument("--out", type=Path, default=Path("reports/accept"),
                   help="folder for the cases (finished ones are reused)")
    p.set_defaults(func=run)


def _conditioning(text: str | None) -> tuple[float, float]:
    from harness.errors import AcceptanceError
    from harness.studies.bench import DEFAULT_CONDITIONING, parsed_conditioning
    from models.fmu.registry import unit_model
    from models.machine import load_machine

    if text is None:
        return DEFAULT_CONDITIONING
    return parsed_conditioning(text, unit_model("SalientSeat", load_machine()), AcceptanceError)


def run(args: argparse.Namespace) -> int:
    from harness.errors import AcceptanceError
    from harness.publish import check_file_destination, check_folder_destination, write_atomic
    from harness.scenario import scenario_names
    from harness.studies.acceptance import acceptance_limits, junit_xml, run_acceptance

    check_folder_destination(args.out, "--out")
    if args.junit:
        check_file_destination(args.junit, "--junit")
    conditioning = _conditioning(args.conditioning)
    names = args.scenarios or [n for n in scenario_names() if acceptance_limits(n)]
    if not names:
        raise AcceptanceError("no scenario with [acceptance.DESIGN] limits to check")
    result = run_acceptance(names, args.out, args.designs, args.workers, conditioning,
                            args.allow_no_limits)
    for name in result.without_limits:
        print(f"SKIP  {name}: no acceptance limits (--allow-no-limits)")
    verdicts = result.verdicts
    if args.junit:
        write_atomic(args.junit, junit_xml(verdicts, result.without_limits))
    if not verdicts:
        print("no acceptance limits in: " + ", ".join(names))
        return 0
    width = max(len(f"{v.limit.scenario_name}/{v.limit.design}") for v in verdicts)
    for v in verdicts:
        lim = v.limit
        mark = "PASS" if v.passed else "FAIL"
        where = f"{lim.scenario_name}/{lim.design}".ljust(width)
        detail = v.error or f"{v.measured:.4g} {'≥' if lim.bound == 'min' else '≤'} {lim.value:g}"
        print(f"{mark}  {where}  {lim.score}_{lim.bound}: {detail}")
    failed = sum(not v.passed for v in verdicts)
    print(f"{len(verdicts) - failed} passed, {failed} failed")
    return 1 if failed else 0
