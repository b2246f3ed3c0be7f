"""``salient-seat soak``: hours of simulated operation through SalientSeat.fmu from C.

Takes the FMU from the build cache (:func:`models.fmu.build.ensure_fmu`), compiles
``fmu_src/tools/soak_driver.c`` into a temporary folder, runs ``shift_10min``'s sensor signals
cycled for ``--hours`` (:func:`harness.studies.soak.soak`) and prints the figures and a verdict
against the limits below (``harness/README.md``, soak). Exit code 1 when any limit is exceeded.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from harness.commands import positive_int
from models.sampling import STEP_SIZE

#: The outputs must equal the compiled step in process exactly (the same generated C) ...
#: and the Python (CasADi) reference to this normalised difference.
SIMULATE_TOLERANCE = 1e-12
#: Resident memory may grow this much between the first and the last chunk (stdio buffers).
RSS_SLACK_KB = 256
#: The last chunk's time per step may exceed the first chunk's by this factor (a slowdown
#: would mean state growing or turning subnormal; the machine's load makes a few % noise).
TIME_RATIO_LIMIT = 1.25
#: The most steps the C master counts (a C ``long``).
MAX_STEPS = 2**63 - 1


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "soak",
        help="long run of SalientSeat.fmu from C: drift, memory and time per step",
        description="Drive SalientSeat.fmu's binary from a C master over HOURS of simulated"
        " operation (shift_10min's sensor signals, cycled), compare output checkpoints with"
        " the compiled step in process (exact) and a first stretch with the Python"
        " reference, report resident memory and time per step per chunk, and print a verdict:"
        " pass when the checkpoints are bit-identical, the reference differs by at most"
        f" {SIMULATE_TOLERANCE:g} (normalised), memory grows by at most {RSS_SLACK_KB} kB, the"
        f" last chunk's time per step is at most {TIME_RATIO_LIMIT:g}× the first's, and no"
        " state is subnormal.",
    )
    p.add_argument("--hours", type=float, default=10.0,
                   help="simulated hours (default 10; enough for one --every interval and"
                   " two --chunk)")
    p.add_argument("--every", type=positive_int, default=6000,
                   help="steps of 5 ms between output checkpoints (default 6000 = 30 s)")
    p.add_argument("--chunk", type=positive_int, default=240_000,
                   help="steps of 5 ms per timed chunk, whose memory and time per step are"
                   " reported (default 240000 = 20 min)")
    p.add_argument("--json", type=Path, help="also write the figures to this file (JSON)")
    p.set_defaults(func=run)


def _seconds(steps: int) -> str:
    return f"{steps * STEP_SIZE:g} s"


def _hours_at_least(steps: int) -> str:
    """The hours of ``steps`` rounded up to four significant digits (so as many give them)."""
    hours = steps * STEP_SIZE / 3600.0
    scale = 10.0 ** (3 - math.floor(math.log10(hours)))
    return f"{math.ceil(hours * scale) / scale:g}"


def soak_steps(hours: float, every: int, chunk: int) -> int:
    """The internal steps of a soak of ``hours``, or an :class:`~harness.errors.OptionError`
    naming the option: ``hours`` a finite number the C master can count the steps of, long
    enough for one output checkpoint (``every`` steps) and two timed chunks (``chunk`` steps:
    the verdict compares the first chunk's memory and time per step with the last's)."""
    from harness.errors import OptionError

    if not (math.isfinite(hours) and hours > 0):
        raise OptionError(f"--hours {hours:g}: expected a positive, finite number of hours")
    if hours * 3600.0 / STEP_SIZE > MAX_STEPS:
        most = MAX_STEPS * STEP_SIZE / 3600.0
        raise OptionError(f"--hours {hours:g}: expected at most {most:.3g} hours ({MAX_STEPS}"
                          " steps, the most the C master counts)")
    steps = round(hours * 3600.0 / STEP_SIZE)
    span = f"--hours {hours:g} ({_seconds(steps)}, {steps} steps)"
    if steps < every:
        raise OptionError(f"{span}: shorter than one output checkpoint interval (--every"
                          f" {every} steps = {_seconds(every)}); expected --hours of at least"
                          f" {_hours_at_least(every)}, or a smaller --every")
    if steps < 2 * chunk:
        raise OptionError(f"{span}: shorter than two timed chunks (--chunk {chunk} steps ="
                          f" {_seconds(chunk)}), and the verdict compares the first chunk with"
                          f" the last; expected --hours of at least"
                          f" {_hours_at_least(2 * chunk)}, or --chunk of at most"
                          f" {steps // 2}")
    return steps


def verdict(figures: dict) -> list[str]:
    """The limits ``figures`` exceed (empty when the soak passes)."""
    failed = []
    if not figures["checkpoints_bit_identical"]:
        failed.append(f"checkpoints differ from the compiled step (max |Δ|"
                      f" {figures['max_abs_diff_vs_step_runner']:.3g})")
    if not figures["max_normalised_diff_vs_simulate"] <= SIMULATE_TOLERANCE:
        failed.append(f"Python reference differs by"
                      f" {figures['max_normalised_diff_vs_simulate']:.3g}"
                      f" (limit {SIMULATE_TOLERANCE:g})")
    growth = figures["rss_kb_end"] - figures["rss_kb_first_chunk"]
    if growth > RSS_SLACK_KB:
        failed.append(f"memory grew {growth} kB (limit {RSS_SLACK_KB} kB)")
    if figures["ns_per_step_last_over_first"] > TIME_RATIO_LIMIT:
        failed.append(f"time per step grew {figures['ns_per_step_last_over_first']:.3g}×"
                      f" (limit {TIME_RATIO_LIMIT:g}×)")
    if figures["subnormal_x_max"]:
        failed.append(f"{figures['subnormal_x_max']} subnormal states")
    return failed


def summary(figures: dict) -> list[str]:
    """The figures as lines a person reads, the verdict last."""
    failed = verdict(figures)
    growth = figures["rss_kb_end"] - figures["rss_kb_first_chunk"]
    lines = [
        f"soak: {figures['steps']} steps ({figures['simulated_hours']:.4g} simulated hours) of"
        " shift_10min through SalientSeat.fmu",
        f"  drift: {figures['checkpoints']} checkpoints"
        f" {'bit-identical to' if figures['checkpoints_bit_identical'] else 'differ from'}"
        f" the compiled step (max |Δ| {figures['max_abs_diff_vs_step_runner']:.3g});"
        f" Python reference max normalised difference"
        f" {figures['max_normalised_diff_vs_simulate']:.3g} (limit {SIMULATE_TOLERANCE:g})",
        f"  memory: {figures['rss_kb_first_chunk']} kB after the first chunk,"
        f" {figures['rss_kb_end']} kB at the end ({growth:+d} kB; limit +{RSS_SLACK_KB} kB)",
        f"  time per step: {figures['ns_per_step_first_chunk']:.0f} ns first chunk,"
        f" {figures['ns_per_step_last_chunk']:.0f} ns last (ratio"
        f" {figures['ns_per_step_last_over_first']:.3g}; limit {TIME_RATIO_LIMIT:g})",
        f"  subnormal states: {figures['subnormal_x_max']}",
    ]
    if failed:
        lines.append("soak: FAIL: " + "; ".join(failed))
    else:
        lines.append("soak: PASS: no drift, flat memory and time per step, no subnormal state")
    return lines


def run(args: argparse.Namespace) -> int:
    import tempfile

    from fmpy import extract

    from harness.publish import check_file_destination, write_atomic
    from harness.studies.soak import FmuBinary, compile_tool, soak
    from models.fmu.build import ensure_fmu
    from models.fmu.registry import unit_model
    from models.machine import load_machine

    if args.json:
        check_file_destination(args.json, "--json")
    steps = soak_steps(args.hours, args.every, args.chunk)
    model = unit_model("SalientSeat", load_machine())
    fmu = ensure_fmu(model)
    with tempfile.TemporaryDirectory(prefix="salient-seat-soak-") as work:
        unzipped = Path(extract(str(fmu), unzipdir=str(Path(work) / "unzipped")))
        driver = compile_tool("soak_driver", Path(work) / "soak_driver")
        figures = soak(driver, FmuBinary.from_unzipped(unzipped), model, steps,
                       every=args.every, chunk=args.chunk)
    if args.json:
        write_atomic(args.json, (json.dumps(figures, indent=2) + "\n").encode())
    print("\n".join(summary(figures)))
    return 1 if verdict(figures) else 0
