"""``salient-seat report``: the paper-style report of a run directory, or the comparison report
of a benchmark folder."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "report",
        help="scores and a report of a run directory or a benchmark folder",
        description="Score a run directory (signals.parquet, events.csv, run.json) and write"
        " report.md, report.html, metrics.csv and figures/*.png; or, given a benchmark folder"
        " (one with cases/ from salient-seat bench), rewrite its comparison report: per case"
        " each design's seat command over the soil-caused seat acceleration, their spectra, the"
        " Pareto front with the lag, and the tables.",
    )
    p.add_argument("run_dir", type=Path, metavar="DIR", help="run directory or benchmark folder")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default: RUN_DIR/report, or the benchmark folder); a"
                   " run's report replaces only a report folder written earlier, a"
                   " benchmark's writes only into a folder holding nothing but a"
                   " benchmark's report")
    p.add_argument("--paper-sign", action="store_true",
                   help="draw torques clockwise-positive, as the paper counts them")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from harness.report.bench_report import check_bench_report_destination, write_bench_outputs
    from harness.report.run_report import build_report
    from harness.studies.bench import bench_table, is_bench_directory

    if is_bench_directory(args.run_dir):
        out = check_bench_report_destination(args.out or args.run_dir, "--out")
        summary = write_bench_outputs(bench_table(args.run_dir), out, args.run_dir)
        print(f"wrote {out / 'bench.md'} and bench.html, summary.csv ({len(summary)} designs"
              " ranked per conditioning), figures/")
        return 0
    path = build_report(args.run_dir, args.out, paper_sign=args.paper_sign)
    print(f"wrote {path} and {path.with_suffix('.html').name}, metrics.csv, figures/")
    return 0
