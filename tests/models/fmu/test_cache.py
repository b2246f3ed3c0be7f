"""The build cache: ``ensure_fmu`` builds each FMU once into a folder named by its GUID (so one
per machine and configuration, side by side) and never writes ``dist/``; ``build-fmu`` writes
``dist/`` with what it is asked for; the FMUs carry a default experiment as long as a work
cycle, and the documented fmpy call returns the whole input."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from harness.cli import main
from models.fmu.build import ensure_fmu, fmu_cache_dir, fmu_files, fmu_guid
from models.fmu.registry import unit_model
from models.fmu.step_model import DEFAULT_STOP_TIME
from models.machine import load_machine
from tests.helpers.fmu_support import input_signals
from tests.helpers.fmu_toy import toy_model
from tests.helpers.machines import write_machine

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture()
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SALIENT_SEAT_CACHE", str(tmp_path / "cache"))
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    return tmp_path / "cache"


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_ensure_fmu_builds_once_into_a_folder_named_by_its_guid(private_cache, fmi_version):
    toy = toy_model()
    path = ensure_fmu(toy, fmi_version)
    guid = fmu_files(toy, fmi_version).guid
    assert path.parent == fmu_cache_dir() / guid.strip("{}")
    assert fmu_cache_dir().parent == private_cache and fmu_guid(path) == guid
    stamp = path.stat().st_mtime_ns
    assert ensure_fmu(toy, fmi_version) == path and path.stat().st_mtime_ns == stamp
    other = dataclasses.replace(
        toy, parameters=(dataclasses.replace(toy.parameters[0], start=7.0), *toy.parameters[1:]))
    beside = ensure_fmu(other, fmi_version)
    assert beside.parent != path.parent and path.exists() and beside.exists()
    assert sorted(p.name for p in path.parent.iterdir()) == [".lock", path.name]
    assert list((private_cache.parent / "work").iterdir()) == []  # no dist/, no build/


def _age(path, days: float) -> None:
    stamp = time.time() - days * 86400.0
    os.utime(path, (stamp, stamp))


def _build_in_a_process(identifier: str, days: str | None = None) -> None:
    """Build the toy FMU ``identifier`` into the cache in a process of its own, which prunes
    the cache when it ends."""
    env = {k: v for k, v in os.environ.items() if k != "SALIENT_SEAT_CACHE_DAYS"}
    if days is not None:
        env["SALIENT_SEAT_CACHE_DAYS"] = days
    code = ("from models.fmu.build import ensure_fmu; from tests.helpers.fmu_toy import"
            f" toy_model; ensure_fmu(toy_model({identifier!r}))")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, check=True)


def test_a_process_that_built_removes_what_was_not_used_for_the_keep_days(private_cache):
    """What a changed machine or source left in the cache goes when a process that built a
    new entry ends (by then it has marked everything it used, so nothing it still needed is
    removed and built again): compiled libraries and FMU folders unused for 30 days. A cached
    FMU used again is kept however old its build, and nothing else in the cache is touched."""
    toy = toy_model()
    used = ensure_fmu(toy).parent
    stale_fmu = fmu_cache_dir() / "0000-stale"
    stale_fmu.mkdir()
    (stale_fmu / "Toy.fmu").write_bytes(b"old")
    stale_library, recent_library = private_cache / "step-old.so", private_cache / "step-new.so"
    other = private_cache / "wine-prefix"
    other.mkdir()
    for path in (stale_library, recent_library):
        path.write_bytes(b"")
    for path, days in ((stale_fmu, 31), (stale_library, 31), (recent_library, 29),
                       (other, 400), (used, 31)):
        _age(path, days)
    assert ensure_fmu(toy).parent == used
    assert used.stat().st_mtime > time.time() - 60  # the use marked it
    _build_in_a_process("ToyKeep", days="0")
    assert stale_fmu.exists() and stale_library.exists()
    _build_in_a_process("ToyOther")
    assert not stale_fmu.exists() and not stale_library.exists()
    assert used.exists() and recent_library.exists() and other.exists()


def test_a_bad_keep_days_setting_is_refused_before_any_work(private_cache, monkeypatch,
                                                            capsys):
    monkeypatch.setenv("SALIENT_SEAT_CACHE_DAYS", "a month")
    assert main(["build-fmu", "--unit", "SalientSeat"]) == 2
    assert ("SALIENT_SEAT_CACHE_DAYS: expected a number of days >= 0 (0 keeps every cache"
            " entry), got 'a month'") in capsys.readouterr().err
    assert not private_cache.exists() and list(Path.cwd().iterdir()) == []


def test_build_fmu_writes_dist_with_what_it_is_asked_for(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["build-fmu", "--unit", "SalientSeat", "--fmi-version", "2"]) == 0
    assert sorted(p.name for p in (tmp_path / "dist").iterdir()) == ["SalientSeat.fmu"]
    cached = ensure_fmu(unit_model("SalientSeat", load_machine()))
    assert fmu_guid(tmp_path / "dist" / "SalientSeat.fmu") == fmu_guid(cached)
    assert "dist/SalientSeat.fmu: written" in capsys.readouterr().out
    assert main(["build-fmu", "--unit", "SalientSeat", "--fmi-version", "2"]) == 0
    assert "dist/SalientSeat.fmu: up to date" in capsys.readouterr().out
    three = write_machine(tmp_path, 3)
    assert main(["build-fmu", "--machine", str(three), "--unit", "SalientSeat",
                 "--fmi-version", "2", "--out", "three"]) == 0
    names = [v.name for v in read_model_description(
        str(tmp_path / "three" / "SalientSeat.fmu")).modelVariables if v.causality == "input"]
    assert names == ["q[1]", "q[2]", "q[3]", "F_x", "F_y", "omega_seat"]
    assert fmu_guid(tmp_path / "dist" / "SalientSeat.fmu") == fmu_guid(cached)  # untouched
    assert main(["build-fmu", "--fmi-version", "4"]) == 2
    assert "--fmi-version 4: expected one of 2, 3" in capsys.readouterr().err


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_the_default_experiment_is_one_work_cycle(fmi_version):
    seat = ensure_fmu(unit_model("SalientSeat", load_machine()), fmi_version)
    experiment = read_model_description(str(seat)).defaultExperiment
    assert float(experiment.stopTime) == DEFAULT_STOP_TIME == 40.0
    assert float(experiment.startTime) == 0.0 and float(experiment.stepSize) == 0.005


def test_the_documented_fmpy_call_returns_the_whole_input():
    """models/README.md §5: ``simulate_fmu(..., stop_time=signals["time"][-1])``."""
    unit = unit_model("SalientSeat", load_machine())
    steps = 2400  # 12 s, longer than fmpy's own 1 s default and shorter than the 40 s
    u = np.zeros((steps, len(unit.inputs)))
    u[:, :4] = load_machine().base.q_nominal
    signals = input_signals(unit, u)
    result = simulate_fmu(str(ensure_fmu(unit)), input=signals, step_size=0.005,
                          output_interval=0.005, stop_time=signals["time"][-1],
                          start_values={"w_ext": 1.0, "cond_pass_hz": 10.0,
                                        "cond_stop_hz": 20.0})
    assert len(result) == steps and result["time"][-1] == pytest.approx(signals["time"][-1])
