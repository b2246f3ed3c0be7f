"""Machine files: the default machine and every error case's message."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import pytest

from models.machine import DEFAULT_MACHINE, MachineFileError, load_machine
from models.machine_parameters import GROUPS, file_field, machine_variables
from tests.helpers.machines import machine_text, scaled_machine_text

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
        (edit(r"^gravity = 9\.81", "gravity = 200"),
         r"top level: field 'gravity': expected a number from 0 to 100 \(FMU parameter"
         r" 'gravity'\), got 200\.0"),
        (edit(r"^a = \[4\.68, 0\.00\]", "a = [150, 0]"),
         r"links\[2\] \(boom\): field 'a\[1\]': expected a number from -100 to 100"
         r" \(FMU parameter 'a_x\[2\]'\), got 150\.0"),
        (edit(r"^m = 1050\.0", "m = 2e9"),
         r"links\[2\] \(boom\): field 'm': expected a number from 1e-06 to 1e\+09"),
        (edit(r"^valve_lag = \[0\.08, 0\.08, 0\.06\]", "valve_lag = [0.08, 20.0, 0.06]"),
         r"hydraulics \(arm\): field 'valve_lag\[2\]': expected a number from 1e-06 to 10"
         r" \(FMU parameter 'valve_lag\[3\]'\), got 20\.0"),
        (edit(r"^point = \[0\.10, 1\.95\]", "point = [0.10, 195.0]"),
         r"seat: field 'point\[2\]': expected a number from -100 to 100"),
        (edit(r"^track_length = 2\.9", "track_length = 290.0"),
         r"base: field 'track_length': expected a number from 0\.001 to 100"),
        (edit(r"^width = 0\.80", "width = 1000.0"),
         r"bucket: field 'width': expected a number from 0\.001 to 100"),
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


def test_a_folder_is_named_a_folder(tmp_path):
    with pytest.raises(MachineFileError, match=re.escape(f"{tmp_path}: is a folder, not a"
                                                         " machine file")):
        load_machine(tmp_path)


def test_a_one_link_machine_with_hydraulics_is_told_it_has_no_actuated_joints(tmp_path):
    from tests.helpers.machines import machine_text

    text = machine_text(2).split("[[links]]")
    one_link = ("[[links]]".join(text[:2]).replace("q_nominal = [0.0, 0.7]", "q_nominal = [0.0]")
                + "\n[hydraulics]\nstiffness = [1e7]\n")
    path = write(tmp_path, one_link)
    with pytest.raises(MachineFileError, match=re.escape(
            f"{path}: hydraulics: a machine of 1 link has no actuated joints")):
        load_machine(path)


def test_base_link_range_is_optional(tmp_path):
    text = edit(r"^q_min = -0\.20\nq_max = 0\.20\n", "")
    machine = load_machine(write(tmp_path, text))
    assert machine.links[0].q_min < 0.0 < machine.links[0].q_max


def test_every_machine_parameter_is_traced_to_its_field_in_the_file(tmp_path):
    # the range check names a field for every parameter the units take from a machine file,
    # and says which ones the plant derives because the file leaves them out
    no_hydraulics = edit(r"^\[hydraulics\]\n(.*\n)*?relief_time.*\n", "")
    machine = load_machine(write(tmp_path, no_hydraulics))
    fields = {v.name: file_field(machine, v.name) for v in machine_variables(machine, GROUPS)}
    assert fields["a_y[3]"] == ("links[3] (arm)", "a[2]", True)
    assert fields["inclinometer[1]"] == ("seat", "point[1]", True)
    assert fields["dump_angle"] == ("bucket", "dump_angle", True)
    assert fields["k_h[2]"] == ("hydraulics (boom)", "stiffness[1]", False)
    assert fields["rate_max[4]"] == ("hydraulics (bucket)", "max_rate[3]", False)
    assert fields["track_centre"] == ("base", "track_centre", True)


@pytest.mark.parametrize(("length", "mass", "ground"),
                         [(0.8, 0.45, 0.8), (1.18, 1.55, 1.1), (1.0, 1.0, 1.0)])
def test_machines_of_other_sizes_are_within_the_parameter_ranges(tmp_path, length, mass,
                                                                 ground):
    machine = load_machine(write(tmp_path, scaled_machine_text(length, mass, ground)))
    assert machine.m.sum() == pytest.approx(mass * (11500 + 1050 + 520 + 400))
    for n in (2, 3, 4, 5):
        assert load_machine(write(tmp_path, machine_text(n))).n == n
