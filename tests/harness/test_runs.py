"""Run directories: written atomically with the umask's permissions, replacing only an earlier
run; every other destination refused before anything is touched; read back checked."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import pytest

from harness.cli import main
from harness.errors import DestinationError, RunDirectoryError
from harness.runs import Run, check_destination, read_run, write_run
from models.errors import UserError
from models.machine import load_machine
from tests.helpers.files import tree
from tests.helpers.synthetic_run import synthetic_signals
from tests.helpers.synthetic_run import write_run as write_synthetic_run


def test_located_errors(tmp_path: Path) -> None:
    run_dir = write_synthetic_run(tmp_path / "bad")
    meta = json.loads((run_dir / "run.json").read_text())
    (run_dir / "run.json").write_text(json.dumps(meta | {"dt": 0.01}))
    with pytest.raises(RunDirectoryError, match=r"run\.json: field 'dt'"):
        read_run(run_dir)
    (run_dir / "run.json").write_text(json.dumps(meta | {"machine": "nowhere.toml"}))
    with pytest.raises(RunDirectoryError, match="field 'machine'"):
        read_run(run_dir)
    (run_dir / "run.json").write_text(json.dumps(meta))
    (run_dir / "events.csv").write_text("kind,t_start,t_end\ndump,5.0,4.0\n")
    with pytest.raises(RunDirectoryError, match="t_start = 5 s: expected t_end >= t_start"):
        read_run(run_dir)
    (run_dir / "events.csv").write_text("kind,start\ndump,5.0\n")
    with pytest.raises(RunDirectoryError, match=r"missing column 't_(start|end)'"):
        read_run(run_dir)


def small_run(duration: float = 1.0) -> Run:
    import pandas as pd

    events = pd.DataFrame({"kind": ["dump"], "t_start": [0.25], "t_end": [0.5]})
    return Run(synthetic_signals(duration), events, load_machine(),
               {"scenario": "synthetic", "design": "paper", "dt": 0.005})


def _earlier_run(tmp: Path) -> Path:
    return write_run(small_run(), tmp / "earlier")


def _with_notes(tmp: Path) -> Path:
    (tmp / "mine").mkdir()
    (tmp / "mine" / "notes.txt").write_text("my notes")
    return tmp / "mine"


def _plain_file(tmp: Path) -> Path:
    (tmp / "log.csv").write_text("t,q1\n0,0\n")
    return tmp / "log.csv"


def _link_to_run(tmp: Path) -> Path:
    (tmp / "link").symlink_to(_earlier_run(tmp), target_is_directory=True)
    return tmp / "link"


def _dangling_link(tmp: Path) -> Path:
    (tmp / "dangling").symlink_to(tmp / "nowhere")
    return tmp / "dangling"


def _run_with_notes(tmp: Path) -> Path:
    run = _earlier_run(tmp)
    (run / "notes.txt").write_text("my notes on this run")
    return run


def _foreign_run_json(tmp: Path) -> Path:
    (tmp / "other").mkdir()
    (tmp / "other" / "run.json").write_text('{"tool": "someone else"}')
    return tmp / "other"


def _under_a_file(tmp: Path) -> Path:
    return _plain_file(tmp) / "run"


@pytest.mark.parametrize(("make", "expected"), [
    (_with_notes, "folder exists and is not a run directory"),
    (_plain_file, "is a file, not a run directory"),
    (_link_to_run, "is a symbolic link"),
    (_dangling_link, "is a symbolic link"),
    (_run_with_notes, "run directory also holds notes.txt"),
    (_foreign_run_json, "is not a run directory"),
    (_under_a_file, "log.csv is a file, not a folder"),
    (lambda tmp: Path("/proc/run"), "cannot write in /proc"),  # not even root can
    (lambda tmp: Path("."), "a run needs a folder of its own"),
    (lambda tmp: Path(".."), "a run needs a folder of its own"),
    (lambda tmp: Path("/"), "a run needs a folder of its own"),
    (lambda tmp: Path("sub/.."), "a run needs a folder of its own"),
    (lambda tmp: tmp.resolve(), "is the current folder or holds it"),
    (lambda tmp: tmp.parent.resolve(), "is the current folder or holds it"),
])
def test_destinations_a_run_may_not_replace_are_refused_and_left_alone(tmp_path, monkeypatch,
                                                                       make, expected):
    monkeypatch.chdir(tmp_path)
    destination = make(tmp_path)
    before = tree(tmp_path)
    with pytest.raises((RunDirectoryError, DestinationError)) as info:
        write_run(small_run(), destination)
    assert str(destination) in str(info.value) and expected in str(info.value), info.value
    assert tree(tmp_path) == before


def test_a_new_folder_an_empty_one_and_an_earlier_run_are_fine(tmp_path):
    for destination in (tmp_path / "a" / "b", tmp_path / "empty"):
        if destination.name == "empty":
            destination.mkdir()
        assert check_destination(destination) == destination
        assert read_run(write_run(small_run(), destination)).meta["scenario"] == "synthetic"
    earlier = write_run(small_run(), tmp_path / "again")
    (earlier / "report").mkdir()  # the default report folder belongs to the run
    write_run(small_run(2.0), earlier)
    assert read_run(earlier).t.size == 400
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "again", "empty"]


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_run_folders_and_files_take_the_umask(tmp_path, umask):
    previous = os.umask(umask)
    try:
        out = write_run(small_run(), tmp_path / "run")
    finally:
        os.umask(previous)
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~umask
    for name in ("signals.parquet", "events.csv", "run.json"):
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o666 & ~umask, name


@pytest.mark.parametrize(("recorded", "expected"), [
    ("gravity = [", "field 'machine_toml': not a machine file"),
    (3, "field 'machine_toml': expected the machine file's text, got 3"),
    ('name = "x"', "field 'machine_toml' (recorded from"),
])
def test_a_bad_recorded_machine_is_named_as_run_json_s_field(tmp_path, recorded, expected):
    """A run's recorded machine text that is not a machine file: the error names run.json and
    its field, not the machine file it was once recorded from (which may be fine)."""
    run_dir = write_synthetic_run(tmp_path / "run")
    meta_path = run_dir / "run.json"
    meta = json.loads(meta_path.read_text()) | {"machine_toml": recorded}
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(UserError) as info:
        read_run(run_dir)
    assert str(info.value).startswith(str(meta_path)) and expected in str(info.value)


@pytest.mark.parametrize("missing", [("run.json",), ("events.csv",),
                                     ("events.csv", "run.json")])
def test_a_run_directory_without_its_files_is_refused_naming_them(tmp_path, capsys, missing):
    """Every run directory a command writes holds all three files (a log replay's events.csv
    is its header alone), so a folder without one is not scored on a guessed machine or as a
    run without events: one line naming the folder and the missing files, nothing written."""
    run_dir = write_synthetic_run(tmp_path / "run")
    for name in missing:
        (run_dir / name).unlink()
    before = tree(tmp_path)
    expected = (f"{run_dir}: no {' and no '.join(missing)} in this folder (a run directory holds"
                " signals.parquet, events.csv and run.json, as salient-seat run writes it)")
    with pytest.raises(RunDirectoryError) as info:
        read_run(run_dir)
    assert str(info.value) == expected
    assert main(["report", str(run_dir)]) == 2
    assert capsys.readouterr().err == f"salient-seat report: error: {expected}\n"
    assert tree(tmp_path) == before


def test_a_run_json_without_a_machine_is_refused_not_run_on_the_default(tmp_path):
    run_dir = write_synthetic_run(tmp_path / "run")
    meta_path = run_dir / "run.json"
    meta = json.loads(meta_path.read_text())
    del meta["machine"]
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(RunDirectoryError) as info:
        read_run(run_dir)
    assert str(info.value) == (f"{meta_path}: missing field 'machine' (expected the path of the"
                               " machine file the run ran on)")


@pytest.mark.parametrize(("field", "value", "expected"), [
    ("dt", "x", "a positive number of seconds"),
    ("dt", -0.005, "a positive number of seconds"),
    ("dt", True, "a positive number of seconds"),
    ("n", 4.5, "a whole number of links of at least 1"),
    ("n", "4", "a whole number of links of at least 1"),
    ("n", 0, "a whole number of links of at least 1"),
    ("machine", 3, "the machine file's path (a string)"),
    ("design", ["paper"], "a string"),
    ("plant_notes", 3, "a list of strings"),
    ("log_notes", "bridged a gap", "a list of strings"),
])
def test_a_wrongly_typed_run_json_field_is_named(tmp_path, capsys, field, value, expected):
    run_dir = write_synthetic_run(tmp_path / "run")
    meta_path = run_dir / "run.json"
    meta_path.write_text(json.dumps(json.loads(meta_path.read_text()) | {field: value}))
    message = f"{meta_path}: field '{field}': expected {expected}, got {value!r}"
    with pytest.raises(RunDirectoryError) as info:
        read_run(run_dir)
    assert str(info.value) == message
    assert main(["report", str(run_dir)]) == 2
    assert capsys.readouterr().err == f"salient-seat report: error: {message}\n"
    assert not (run_dir / "report").exists()
