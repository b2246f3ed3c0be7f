"""The ``salient-seat`` command line: one subcommand per module in :data:`COMMANDS`.

Each command module exposes ``register(subparsers)``, which adds its parser and sets
``func`` to a callable taking the parsed arguments and returning an exit code. Command modules
import only the standard library at the top, and what a command needs (CasADi, pandas, fmpy,
Matplotlib, SciPy) inside its function, so ``--help`` starts at once.

Errors in what the user gave (:class:`~models.errors.UserError`) print one line and exit 2;
Ctrl-C prints one line and exits 130, SIGTERM the same with 143 (it raises
:class:`~harness.errors.Terminated`, a KeyboardInterrupt, so the same clean-up runs; results
are written atomically, so nothing partial is left); anything else is a programming error and
shows its traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import signal
import sys
import threading
from collections.abc import Iterator

from harness.errors import Terminated
from models.errors import UserError

#: Modules that contribute a subcommand, in the order ``--help`` lists them.
COMMANDS = (
    "harness.commands.main",
    "harness.commands.decompose",
    "harness.commands.run",
    "harness.commands.bench",
    "harness.commands.accept",
    "harness.commands.report",
    "harness.commands.build_fmu",
    "harness.commands.build_ssp",
    "harness.commands.soak",
)


def parser() -> argparse.ArgumentParser:
    """The full argument parser with every registered subcommand."""
    top = argparse.ArgumentParser(
        prog="salient-seat",
        description="Motion-seat co-simulation unit and evaluation harness for a remotely"
        " operated hydraulic excavator.",
    )
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return top


#: Exit status after Ctrl-C (128 + SIGINT, as shells report it).
INTERRUPTED = 130
#: Exit status after SIGTERM (128 + SIGTERM).
TERMINATED = 128 + signal.SIGTERM


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """While the command runs, SIGTERM raises :class:`Terminated` in this process (a worker
    forked from it dies of SIGTERM as before)."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signals reach only the main thread
        return
    pid = os.getpid()

    def terminate(signum: int, _frame: object) -> None:
        if os.getpid() != pid:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        raise Terminated

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def check_cache_settings() -> None:
    """Refuse a bad build-cache setting (``$SALIENT_SEAT_CACHE_DAYS``, ``$SALIENT_SEAT_CACHE``)
    before any work, not at the first build, nor in every case of a benchmark."""
    from models.cache_policy import cache_keep_days

    cache_keep_days()
    if os.environ.get("SALIENT_SEAT_CACHE"):
        from models.native import cache_dir  # loads CasADi: only when the folder is given

        cache_dir()


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        check_cache_settings()
        with _sigterm_as_interrupt():
            return int(args.func(args) or 0)
    except UserError as exc:
        print(f"salient-seat {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        stopped = "terminated" if isinstance(exc, Terminated) else "interrupted"
        print(f"salient-seat {args.command}: {stopped} (nothing is left half-written)",
              file=sys.stderr)
        return TERMINATED if isinstance(exc, Terminated) else INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
