"""``salient-seat decompose``: the torque decomposition of a signal file (``models/README.md``
§3 and §7)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "decompose",
        help="partial torques, motion-propagation components and joint 1's sources of a record",
        description="Decompose the joint torques of a recorded or simulated trajectory. Input:"
        " CSV or Parquet with t, q1..qn and optionally F_x, F_y, dq1..dqn, ddq1..ddqn (without"
        " derivatives the paper's offline conditioning makes them).",
    )
    p.add_argument("--machine", type=Path, default=None,
                   help="machine file (TOML; default: the shipped SK135SR-5)")
    p.add_argument("--input", type=Path, required=True, help="signal file (.csv or .parquet)")
    p.add_argument("--output", type=Path, required=True, help="output table (.csv or .parquet)")
    p.add_argument("--pass-hz", type=float, default=None,
                   help="conditioning pass edge, Hz (default: the paper's, 1 Hz)")
    p.add_argument("--stop-hz", type=float, default=None,
                   help="conditioning stop edge, Hz (default: the paper's, 3 Hz)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from harness.decomposition_table import decomposition_table
    from harness.designs import check_parameters
    from harness.errors import DestinationError, OptionError
    from harness.publish import check_file_destination, same_file
    from harness.signals import read_signals, sampling_rate, table_format, write_table
    from models.conditioning.offline import PAPER_PASS_HZ, PAPER_STOP_HZ
    from models.fmu.registry import unit_model
    from models.machine import DEFAULT_MACHINE, load_machine

    check_file_destination(args.output, "--output")
    table_format(args.output)
    if same_file(args.input, args.output):
        raise DestinationError(f"--output {args.output}: is the --input file {args.input};"
                               " expected another file (it would replace its own input)")
    machine = load_machine(args.machine or DEFAULT_MACHINE)
    pass_hz = PAPER_PASS_HZ if args.pass_hz is None else args.pass_hz
    stop_hz = PAPER_STOP_HZ if args.stop_hz is None else args.stop_hz
    check_parameters(unit_model("SalientSeat", machine),
                     {"cond_pass_hz": pass_hz, "cond_stop_hz": stop_hz}, "decompose", "options",
                     labels={"cond_pass_hz": "--pass-hz", "cond_stop_hz": "--stop-hz"})
    signals = read_signals(args.input)
    nyquist = sampling_rate(signals, str(args.input)) / 2.0
    if stop_hz >= nyquist:
        raise OptionError(f"--stop-hz {stop_hz:g}: expected below the Nyquist frequency of"
                          f" {args.input} ({nyquist:g} Hz)")
    table = decomposition_table(machine, signals, str(args.input), pass_hz, stop_hz)
    write_table(table, args.output)
    print(f"wrote {args.output}: {len(table)} samples, {table.shape[1]} columns")
    return 0
