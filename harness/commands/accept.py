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
    p.add_argument("--workers", type=positive_int, default=None,
                   help="local processes (default: cores)")
    p.add_argument("--out", type=Path, default=Path("reports/accept"),
                   help="folder for the cases (default %(default)s; finished ones are reused):"
                   " a new or empty folder or one accept wrote, never a folder of anything"
                   " else")
    p.set_defaults(func=run)


#: The folder of its cases, what ``accept`` writes into its ``--out`` (besides its mark).
CASES = "cases"


def _unmarked_accept_folder(folder: Path) -> bool:
    """True for a folder accept wrote before it marked its folders: its cases, nothing else."""
    from harness.studies.bench import is_bench_directory

    return is_bench_directory(folder) and [p.name for p in folder.iterdir()] == [CASES]


def accept_entries(out: Path, junit: Path | None = None) -> frozenset[str]:
    """What an accept folder may hold: its cases, the comparison report ``salient-seat report``
    writes beside them, and the ``--junit`` file when it is written there."""
    from harness.report.bench_report import is_bench_report_entry

    report = [p.name for p in out.iterdir() if is_bench_report_entry(p)] if out.is_dir() else []
    mine = [junit.name] if junit and junit.absolute().parent == out.absolute() else []
    return frozenset({CASES, *report, *mine})


def check_destination(out: Path, junit: Path | None = None) -> Path:
    """``out`` as accept's ``--out``, before any case runs: a new or empty folder or one accept
    wrote (:func:`harness.publish.check_owned_folder`), never a run directory, a benchmark's
    folder or a folder of the user's own files."""
    from harness.publish import check_owned_folder

    return check_owned_folder(out, "--out", "accept", accept_entries(out, junit),
                              _unmarked_accept_folder)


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
    from harness.publish import check_file_destination, write_atomic
    from harness.scenario import scenario_names
    from harness.studies.acceptance import acceptance_limits, junit_xml, run_acceptance

    check_destination(args.out, args.junit)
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
        detail = v.error or f"{v.measured:.4g} {_relation(lim.bound, v.passed)} {lim.value:g}"
        print(f"{mark}  {where}  {lim.score}_{lim.bound}: {detail}")
    failed = sum(not v.passed for v in verdicts)
    print(f"{len(verdicts) - failed} passed, {failed} failed")
    return 1 if failed else 0


def _relation(bound: str, passed: bool) -> str:
    """How a measured value stands to its limit: what holds when it passes (``≥`` a minimum,
    ``≤`` a maximum), what breaks it when it fails (``<``, ``>``)."""
    if bound == "min":
        return "≥" if passed else "<"
    return "≤" if passed else ">"
