"""harness/README.md describes every option of every command (README.md promises it): each long
option a command's parser takes is in that command's rows of the README's command table."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from harness import cli

README = Path(__file__).resolve().parents[2] / "harness" / "README.md"


def subcommands() -> dict[str, argparse.ArgumentParser]:
    """Every subcommand's parser, by name."""
    actions = [a for a in cli.parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(actions[0].choices)


def long_options(parser: argparse.ArgumentParser) -> list[str]:
    return [s for a in parser._actions for s in a.option_strings
            if s.startswith("--") and s != "--help"]


def command_rows(command: str) -> str:
    """The rows of the README's command table that describe ``command``."""
    start = re.compile(rf"^\| `salient-seat {re.escape(command)}[ `]")
    return "\n".join(line for line in README.read_text(encoding="utf-8").splitlines()
                     if start.match(line))


@pytest.mark.parametrize("command", list(subcommands()))
def test_every_option_of_every_command_is_in_its_readme_rows(command):
    rows = command_rows(command)
    assert rows, f"harness/README.md has no row for salient-seat {command}"
    missing = [option for option in long_options(subcommands()[command])
               if not re.search(rf"{re.escape(option)}(?![\w-])", rows)]
    assert not missing, f"salient-seat {command}: {missing} not in harness/README.md's rows"


def test_the_options_are_read_from_the_parsers():
    assert "--sample-seed" in long_options(subcommands()["bench"])
    assert set(subcommands()) == {name.rsplit(".", 1)[1].replace("_", "-")
                                  for name in cli.COMMANDS}
