"""Input mistakes the commands name as what they are: a folder given where a file is expected,
a parameter name with the nearest names as suggestions; each one line, exit status 2, before
anything runs and with nothing written."""

from __future__ import annotations

import pytest

import harness.simulation.direct as direct
from tests.helpers.files import assert_refused_in_one_line


@pytest.fixture
def place(tmp_path, monkeypatch):
    """The test's folder as the current one, with a folder ``adir``; runs replaced by a
    failure."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "adir").mkdir()
    monkeypatch.setattr(direct, "run_direct", lambda *a, **k: pytest.fail("the run started"))
    return tmp_path


CASES = [
    (["run", "adir", "--backend", "direct", "--out", "r"],
     "adir: is a folder, not a scenario file (expected a scenario's .toml file or the name of"
     " one in scenarios/)"),
    (["run", "--log", "adir", "--backend", "direct", "--out", "r"],
     "adir: is a folder, not a signal file (expected a .csv or .parquet file)"),
    (["decompose", "--input", "adir", "--output", "o.csv"],
     "adir: is a folder, not a signal file (expected a .csv or .parquet file)"),
    (["run", "bucket_impact", "--backend", "direct", "--set", "w_foo=1", "--out", "r"],
     "--set: override: unknown parameter 'w_foo' (did you mean w_ext, w_grav, w_vel, w_acc?)"),
    (["run", "bucket_impact", "--backend", "direct", "--set", "q_foo=1", "--out", "r"],
     "--set: override: unknown parameter 'q_foo' (did you mean q_min[1…4], q_max[1…4],"
     " q_margin?)"),
    (["run", "bucket_impact", "--backend", "direct", "--set", "cond_pass=1", "--out", "r"],
     "--set: override: unknown parameter 'cond_pass' (did you mean cond_pass_hz,"
     " identify_cond_pass_hz?)"),
    (["run", "bucket_impact", "--backend", "direct", "--set", "foo=1", "--out", "r"],
     "--set: override: unknown parameter 'foo' (expected a SalientSeat parameter, listed in"
     " models/README.md under 'The SalientSeat FMU')"),
]


@pytest.mark.parametrize(("arguments", "expected"), CASES, ids=[" ".join(c[0]) for c in CASES])
def test_an_input_mistake_is_named_for_what_it_is(place, capsys, arguments, expected):
    assert_refused_in_one_line(place, capsys, arguments, expected)
