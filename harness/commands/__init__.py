"""The ``salient-seat`` subcommands (:mod:`harness.cli`), and the option types they share."""

from __future__ import annotations

import argparse


def positive_int(text: str) -> int:
    """An argparse ``type``: a whole number of at least 1 (a count of workers, samples or
    steps), so ``--workers -1`` is one line naming the option, exit status 2."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value
