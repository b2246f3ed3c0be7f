"""Machine files: the default machine and every error case's message."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import pytest

from models.machine import DEFAULT_MACHINE, MachineFileError, load_machine

DEFAULT_TEXT = Path(DEFAULT_MACHINE).read_text()


def test_default_machine_has_the_spec_table():
    machine = load_machine()
    assert machine.n == 4
    assert [link.name for link in machine.links] == ["base", "boom", "arm", "bucket"]
    assert machine.links[1].a == (4.68, 0.0)
    assert machine.links[3].c == (0.50, 0.15)
    assert machine.m.sum() == pytest.approx(11500 + 1050 + 520 + 400)
    assert machine.chain_parameters().size == 6 * 4 + 1


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "broken.toml"
    path.write_text(text)
    return path


def edit(pattern: str, replacement: str, count: int = 1) -> str:
    text, done = re.subn(pattern, replacement, DEFAULT_TEXT, count=count, flags=re.M)
    assert done, pattern
    return text


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (edit(r"^m = 1050\.0\n", ""), r"links\[2\] \(boom\): missing field 'm'"),
        (edit(r"^a = \[2\.50, 0\.00\]", "a = [2.50]"),
         r"links\[3\] \(arm\): field 'a': expected a list of 2 finite numbers"),
        (edit(r"^m = 400\.0", "m = -400.0"),
         r"links\[4\] \(bucket\): field 'm': expected a positive number, got -400\.0"),
        (edit(r"^I = 2100\.0", "I = 0.0"),
         r"links\[2\] \(boom\): field 'I': expected a positive number"),
        (edit(r"^I = 310\.0", "I = nan"),
         r"links\[3\] \(arm\): field 'I': expected a finite number, got nan"),
        (edit(r"^c = \[2\.10, 0\.25\]", "c = [2.10, nan]"),
         r"links\[2\] \(boom\): field 'c': expected a list of 2 finite numbers"),
        (edit(r"^I = 70\.0", "I = 70.0\nmass = 3.0"),
         r"links\[4\] \(bucket\): unknown key 'mass'"),
        (edit(r"^gravity = 9\.81", "gravity = 9.81\ncolour = 'yellow'"),
         r"top level: unknown key 'colour'"),
        (edit(r"^k_b = 1\.942e7", "k_b = 'stiff'"),
         r"base: field 'k_b': expected a finite number, got 'stiff'"),
        (edit(r"^q_max = 1\.20", "q_max = -0.80"),
         r"links\[2\] \(boom\): field 'q_max': expected a number greater than q_min"),
        (edit(r"^q_min = -2\.70\n", ""), r"links\[3\] \(arm\): missing field 'q_min'"),
        (edit(r"^point = \[0\.10, 1\.95\]", "point = [0.10, 1.95, 0.0]"),
         r"seat: field 'point': expected a list of 2 finite numbers"),
        (edit(r"^q_nominal = \[0\.0, 0\.6981317007977318", "q_nominal = [0.0, 2.5"),
         r"base: field 'q_nominal\[2\]': expected an angle within joint 2's \(boom\) range"
         r" -0\.7 … 1\.2 rad, got 2\.5"),
        (edit(r"^q_nominal = \[0\.0,", "q_nominal = [0.3,"),
         r"base: field 'q_nominal\[1\]': expected an angle within joint 1's \(base\) range"),
        ("gravity = [1", r"not valid TOML"),
    ],
)
def test_every_error_names_file_place_and_field(tmp_path, text, expected):
    path = write(tmp_path, text)
    with pytest.raises(MachineFileError) as info:
        load_machine(path)
    message = str(info.value)
    assert message.startswith(str(path)), message
    assert re.search(expected, message), message


def test_nan_in_toml_is_really_nan():
    # the case above relies on TOML's nan literal reaching the loader as a float NaN
    assert math.isnan(tomllib.loads("x = nan")["x"])


def test_missing_file_is_named(tmp_path):
    with pytest.raises(MachineFileError, match="cannot read machine file"):
        load_machine(tmp_path / "none.toml")


def test_base_link_range_is_optional(tmp_path):
    text = edit(r"^q_min = -0\.20\nq_max = 0\.20\n", "")
    machine = load_machine(write(tmp_path, text))
    assert machine.links[0].q_min < 0.0 < machine.links[0].q_max
