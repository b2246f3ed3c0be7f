"""``salient-seat run`` as a user runs it: any machine size through both backends, logs through the
FMU binary, options used or refused (never ignored), FMUs from the build cache (``dist/`` left
alone), bad destinations and bad values refused before anything runs, Ctrl-C and errors leaving
no temporary folders behind."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import harness.simulation.direct as direct
from harness.cli import main
from harness.errors import CosimError
from harness.runs import read_run
from harness.scenario import load_scenario, scenario_path
from harness.simulation.direct import run_seat
from harness.simulation.fmpy_master import run_fmu
from harness.studies.bench import Case, safe_case_row
from models.fmu.build import ensure_fmu, fmu_cache_dir, fmu_guid
from models.fmu.registry import unit_model
from models.machine import DEFAULT_MACHINE, load_machine
from tests.helpers.machines import write_scenario, write_site_scenario
from tests.helpers.tables import assert_signals_close

ROOT = Path(__file__).resolve().parents[3]
SCENARIO = "bucket_impact"
META_FIELDS = {"scenario", "scenario_file", "duration", "design", "designs_file", "parameters",
               "machine", "n", "dt", "backend", "wall_time_s"}


@pytest.fixture(autouse=True)
def private_tmp(tmp_path, monkeypatch):
    """A temporary folder of the test's own, so what a run leaves there can be counted."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_machines_of_2_to_5_links_run_end_to_end_through_both_backends(tmp_path, n,
                                                                       private_tmp):
    scenario = write_scenario(tmp_path, n)
    runs = {}
    for backend in ("direct", "fmu"):
        out = tmp_path / backend
        assert main(["run", str(scenario), "--design", "selective_all", "--backend", backend,
                     "--out", str(out)]) == 0
        runs[backend] = read_run(out)
    assert runs["fmu"].meta["backend"] == "fmu" and runs["direct"].meta["n"] == n
    assert_signals_close(runs["direct"].signals, runs["fmu"].signals)
    signals = runs["fmu"].signals
    assert {f"tau_ex{k}" for k in range(1, n + 1)} <= set(signals.columns)
    assert f"q{n + 1}" not in signals.columns and len(signals) == 400
    # every one of the 3n + 1 sources weighted 1: the selection is the whole estimate
    np.testing.assert_allclose(signals["alpha_sel"], signals["alpha_total"], rtol=0,
                               atol=1e-9 * np.abs(signals["alpha_total"]).max())
    assert list(private_tmp.iterdir()) == []


def test_runs_take_fmus_from_the_cache_and_leave_dist_alone(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    dist = tmp_path / "dist"
    dist.mkdir()
    (dist / "SalientSeat.fmu").write_bytes(b"the FMU this user built")
    scenario = write_scenario(tmp_path, 3)
    assert main(["run", str(scenario), "--out", "three"]) == 0
    assert main(["run", SCENARIO, "--out", "four"]) == 0
    assert sorted(p.name for p in dist.iterdir()) == ["SalientSeat.fmu"]
    assert (dist / "SalientSeat.fmu").read_bytes() == b"the FMU this user built"
    cached = {p.parent.name for p in fmu_cache_dir().glob("*/SalientSeat.fmu")}
    assert len(cached) >= 2  # the 3-link and the 4-link SalientSeat side by side
    for p in fmu_cache_dir().glob("*/*.fmu"):
        assert fmu_guid(p).strip("{}") == p.parent.name


def test_a_log_replay_runs_through_the_fmu_binary_when_asked(tmp_path):
    base = tmp_path / "sim"
    assert main(["run", SCENARIO, "--backend", "direct", "--out", str(base)]) == 0
    log = read_run(base).signals[["t", "q1", "q2", "q3", "q4", "F_x", "F_y", "omega_seat"]]
    log.to_csv(tmp_path / "recorded.csv", index=False)
    replays = {}
    for backend, version in (("fmu", []), ("fmu", ["--fmi-version", "3"]), ("direct", [])):
        out = tmp_path / f"replay-{backend}{''.join(version)}"
        assert main(["run", "--log", str(tmp_path / "recorded.csv"), "--backend", backend,
                     *version, "--set", "cond_pass_hz=10", "--set", "cond_stop_hz=20",
                     "--out", str(out)]) == 0
        replays[out.name] = read_run(out)
        assert replays[out.name].meta["backend"] == backend
    assert replays["replay-fmu"].meta["fmi_version"] == 2
    assert replays["replay-fmu--fmi-version3"].meta["fmi_version"] == 3
    assert "fmi_version" not in replays["replay-direct"].meta
    expected = run_seat(load_machine(), log.drop(columns="t").to_numpy(),
                        {"w_ext": 1.0, "source_mode": 0, "cond_pass_hz": 10.0,
                         "cond_stop_hz": 20.0})
    for run in replays.values():
        got = run.signals[expected.columns].to_numpy(dtype=float)
        np.testing.assert_array_equal(got, expected.to_numpy(dtype=float))
    meta = replays["replay-fmu"].meta
    assert META_FIELDS - {"scenario", "scenario_file"} | {"log", "log_notes"} <= set(meta)
    assert meta["duration"] == pytest.approx(10.0)


def test_fmi_version_3_runs_the_fmi3_fmus_and_gives_the_fmi2_signals(tmp_path):
    runs = {}
    for version in ("2", "3"):
        out = tmp_path / f"fmi{version}"
        assert main(["run", SCENARIO, "--fmi-version", version, "--out", str(out)]) == 0
        runs[version] = read_run(out)
    assert [runs[v].meta["fmi_version"] for v in ("2", "3")] == [2, 3]
    assert len(runs["3"].signals) == 2000 and not runs["3"].events.empty
    pd.testing.assert_frame_equal(runs["3"].signals, runs["2"].signals, check_exact=True)


@pytest.mark.parametrize(("options", "expected"), [
    (["--backend", "direct", "--fmi-version", "3"],
     "--fmi-version 3: only the fmu backend runs FMUs"),
    (["--fmi-version", "4"], "--fmi-version 4: expected one of 2, 3"),
])
def test_a_wrong_fmi_version_is_refused_before_anything_runs(tmp_path, monkeypatch, capsys,
                                                             options, expected):
    import harness.simulation.fmpy_master as master

    monkeypatch.setattr(direct, "run_direct", lambda *a, **k: pytest.fail("ran"))
    monkeypatch.setattr(master, "run_fmu", lambda *a, **k: pytest.fail("ran"))
    out = tmp_path / "run"
    assert main(["run", SCENARIO, *options, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("salient-seat run: error: ") and expected in err, err
    assert not out.exists()


def test_a_scenario_runs_on_the_machine_given_with_machine(tmp_path):
    heavy = tmp_path / "heavy.toml"
    heavy.write_text(DEFAULT_MACHINE.read_text().replace("m = 1050.0", "m = 2100.0"))
    out = tmp_path / "run"
    assert main(["run", SCENARIO, "--machine", str(heavy), "--backend", "direct",
                 "--out", str(out)]) == 0
    run = read_run(out)
    assert run.meta["machine"] == str(heavy) and run.machine.links[1].m == 2100.0
    inputs = run.signals[["q1", "q2", "q3", "q4", "F_x", "F_y", "omega_seat"]].to_numpy()
    seat = run_seat(load_machine(heavy), inputs, run.meta["parameters"])
    np.testing.assert_array_equal(run.signals["tau1"], seat["tau1"])
    default = run_seat(load_machine(), inputs, run.meta["parameters"])
    assert np.max(np.abs(default["tau1"] - seat["tau1"])) > 1e3  # the boom's mass counts


def test_a_run_carries_its_machine_to_any_folder_and_past_any_edit(tmp_path, monkeypatch):
    """A user's own machine file named like the shipped one, given relative to the user's
    folder: ``run.json`` records it absolute and with its text, so the run read from another
    folder, after the file was edited and then removed, is still the heavy machine it ran on
    (not the shipped one of the same name), and its report's torques are that machine's."""
    user = tmp_path / "user"
    (user / "mm").mkdir(parents=True)
    heavy = user / "mm" / "sk135sr5.toml"
    heavy.write_text(DEFAULT_MACHINE.read_text().replace("m = 1050.0", "m = 2100.0"))
    monkeypatch.chdir(user)
    assert main(["run", SCENARIO, "--machine", "mm/sk135sr5.toml", "--backend", "direct",
                 "--out", "rmm"]) == 0
    meta = json.loads((user / "rmm" / "run.json").read_text())
    assert meta["machine"] == str(heavy.resolve())
    assert Path(meta["designs_file"]).is_absolute()
    heavy.write_text(DEFAULT_MACHINE.read_text())
    monkeypatch.chdir(tmp_path)
    heavy.unlink()
    run = read_run(user / "rmm")
    assert run.machine.links[1].m == 2100.0
    inputs = run.signals[["q1", "q2", "q3", "q4", "F_x", "F_y", "omega_seat"]].to_numpy()
    np.testing.assert_array_equal(run_seat(run.machine, inputs, run.meta["parameters"])["tau1"],
                                  run.signals["tau1"])


def test_a_report_reads_the_scenario_the_run_ran_not_the_file_as_it_is_now(tmp_path):
    """The report's plant readings (bucket fill, rocking modes) come from the scenario the run
    recorded: after the scenario file is edited (a soil ten times lighter) and its machine
    file moved away, the report's study table is the one made right after the run."""
    user = tmp_path / "user"
    user.mkdir()
    (user / "mymachine.toml").write_text(DEFAULT_MACHINE.read_text())
    text = scenario_path(SCENARIO).read_text()
    assert 'machine = "sk135sr5"' in text
    scenario = user / "impact.toml"
    scenario.write_text(text.replace('machine = "sk135sr5"', 'machine = "mymachine.toml"'))
    out = tmp_path / "run"
    assert main(["run", str(scenario), "--backend", "direct", "--out", str(out)]) == 0
    assert main(["report", str(out), "--out", str(tmp_path / "first")]) == 0
    assert "\ndensity = 2000.0\n" in scenario.read_text()
    scenario.write_text(scenario.read_text().replace("\ndensity = 2000.0\n",
                                                     "\ndensity = 200.0\n"))
    (user / "mymachine.toml").rename(user / "moved.toml")
    assert main(["report", str(out), "--out", str(tmp_path / "again")]) == 0
    first = (tmp_path / "first" / "study.csv").read_text()
    assert "bucket fill" in first
    assert (tmp_path / "again" / "study.csv").read_text() == first


def test_run_json_has_every_field_and_events_lie_on_the_sample_grid(tmp_path):
    out = tmp_path / "run"
    assert main(["run", SCENARIO, "--backend", "direct", "--out", str(out)]) == 0
    meta = json.loads((out / "run.json").read_text())
    assert set(meta) >= META_FIELDS
    assert meta["duration"] == 10.0 and meta["scenario_file"].endswith("bucket_impact.toml")
    text = (out / "events.csv").read_text().splitlines()[1:]
    assert text
    for line in text:
        for field in line.split(",")[1:]:
            k = round(float(field) / 0.005)
            assert field == repr(round(k * 0.005, 9)), line  # 9.465, never 9.465000000000002


@pytest.mark.parametrize(("options", "expected"), [
    (["--set", "source_mode=0.5"], "field 'source_mode': expected an integer, got 0.5"),
    (["--set", "bandstop=0.5"], "field 'bandstop': expected true or false"),
    (["--set", "cond_pass_hz=5", "--set", "cond_stop_hz=2"],
     "'cond_pass_hz' = 5 must be below 'cond_stop_hz' = 2"),
    (["--design", "naive", "--set", "cond_stop_hz=10"],
     "'cond_pass_hz' = 20 must be below 'cond_stop_hz' = 10"),
    (["--set", "bandstop_low_hz=6"], "'bandstop_low_hz' = 6 must be below"),
    (["--design", "selectiv_ext"], "no design named 'selectiv_ext' (did you mean"
     " 'selective_ext'?"),
    (["--machine", "nowhere.toml"], "nowhere.toml: cannot read machine file"),
])
def test_bad_values_are_refused_before_anything_runs(tmp_path, monkeypatch, capsys, options,
                                                     expected):
    def must_not_run(*_args, **_kwargs):
        raise AssertionError("the run started before its input was checked")

    monkeypatch.setattr(direct, "run_direct", must_not_run)
    out = tmp_path / "run"
    assert main(["run", SCENARIO, "--backend", "direct", *options, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("salient-seat run: error: ") and expected in err, err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


def test_decompose_refuses_the_same_disordered_edges(tmp_path, capsys):
    signals = tmp_path / "s.csv"
    t = np.arange(400) * 0.005
    pd.DataFrame({"t": t, "q1": 0 * t, "q2": 0.7 + 0 * t, "q3": -1.7 + 0 * t,
                  "q4": -1.0 + 0 * t}).to_csv(signals, index=False)
    assert main(["decompose", "--input", str(signals), "--output", str(tmp_path / "o.csv"),
                 "--pass-hz", "5", "--stop-hz", "2"]) == 2
    assert "'--pass-hz' = 5 must be below '--stop-hz' = 2" in capsys.readouterr().err
    assert main(["decompose", "--input", str(signals), "--output", str(tmp_path / "o.csv"),
                 "--stop-hz", "120"]) == 2
    assert "field '--stop-hz': expected a number in [0.02, 99]" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()


def test_a_bad_destination_is_refused_before_the_run(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(direct, "run_direct", lambda *a, **k: pytest.fail("ran"))
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "notes.txt").write_text("mine")
    assert main(["run", SCENARIO, "--backend", "direct", "--out", str(tmp_path / "notes")]) == 2
    assert "refusing to replace it" in capsys.readouterr().err
    assert (tmp_path / "notes" / "notes.txt").read_text() == "mine"
    monkeypatch.chdir(tmp_path)
    assert main(["run", SCENARIO, "--backend", "direct", "--out", "."]) == 2
    assert "a run needs a folder of its own" in capsys.readouterr().err
    default = tmp_path / "reports" / "runs" / f"{SCENARIO}-selective_ext"
    default.parent.mkdir(parents=True)
    default.write_text("not a run")  # the default destination is checked before the run too
    assert main(["run", SCENARIO, "--backend", "direct"]) == 2
    assert "is a file, not a run directory" in capsys.readouterr().err
    assert default.read_text() == "not a run"


def test_a_duration_beyond_the_limit_is_refused_with_the_limit_and_why(tmp_path, capsys):
    text = (ROOT / "scenarios" / f"{SCENARIO}.toml").read_text()
    scenario = tmp_path / "long.toml"
    scenario.write_text(text.replace("duration = 10.0", "duration = 1e9"))
    assert "duration = 1e9" in scenario.read_text()
    assert main(["run", str(scenario), "--backend", "direct", "--out",
                 str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "field 'duration': expected at most 3600, got 1000000000.0" in err
    assert "in memory" in err and len(err.strip().splitlines()) == 1


def test_ctrl_c_prints_one_line_exits_130_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(direct, "run_seat", interrupted)
    assert main(["run", SCENARIO, "--backend", "direct", "--out", str(tmp_path / "run")]) == 130
    err = capsys.readouterr().err
    assert err == "salient-seat run: interrupted (nothing is left half-written)\n"
    assert [p.name for p in tmp_path.iterdir()] == ["tmp"]


def test_fmu_runs_remove_their_unpacked_fmus_after_success_and_error(tmp_path, private_tmp):
    assert main(["run", SCENARIO, "--out", str(tmp_path / "ok")]) == 0
    assert list(private_tmp.iterdir()) == []
    machine = load_machine()
    fmus = [ensure_fmu(unit_model(name, machine)) for name in ("ExcavatorPlant", "SalientSeat")]
    with pytest.raises(CosimError, match="cond_pass_hz"):  # refused by the FMU itself
        run_fmu(load_scenario(SCENARIO), {"cond_pass_hz": 500.0}, *fmus)
    assert list(private_tmp.iterdir()) == []


def _unpacked_fmus(folder: Path) -> list[str]:
    """The FMUs unpacked in ``folder`` (``salient-seat-<model>-<random>``), sorted."""
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("salient-seat-"))


@pytest.mark.parametrize(("stop", "status", "said"), [
    (signal.SIGINT, 130, "interrupted"),
    (signal.SIGTERM, 143, "terminated"),
])
def test_a_real_interrupt_of_an_fmu_run_cleans_up(tmp_path, private_tmp, stop, status, said):
    """SIGINT (Ctrl-C) or SIGTERM to a running ``salient-seat run`` once its FMUs are unpacked
    (the plant, its twin, the seat): one line, status 130 or 143, no unpacked FMU left in its
    temporary folder, no run directory, no partial one. (``shift_10min``: ten minutes of
    machine time, many seconds.)"""
    env = os.environ | {"TMPDIR": str(private_tmp)}
    command = [sys.executable, "-m", "harness.cli", "run", "shift_10min", "--backend", "fmu",
               "--out", str(tmp_path / "run")]
    # a shell that starts the suite in the background passes SIGINT on as ignored, and Python
    # keeps an ignored SIGINT: give the child the default disposition an interactive user has
    process = subprocess.Popen(command, cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while len(_unpacked_fmus(private_tmp)) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    # other temporary folders come and go meanwhile (the C that CasADi generates to key the
    # build cache): only the unpacked FMUs are waited for
    unpacked = _unpacked_fmus(private_tmp)
    assert [n.rsplit("-", 1)[0] for n in unpacked] == [
        "salient-seat-ExcavatorPlant", "salient-seat-ExcavatorPlantTwin",
        "salient-seat-SalientSeat"], unpacked
    assert process.poll() is None, process.stderr.read()
    time.sleep(0.5)
    process.send_signal(stop)
    _, err = process.communicate(timeout=60)
    assert process.returncode == status, err
    assert err.strip().splitlines()[-1] == (f"salient-seat run: {said} (nothing is left"
                                            " half-written)")
    assert list(private_tmp.iterdir()) == [] and not (tmp_path / "run").exists()
    assert not list(tmp_path.glob(".run.*"))


def test_a_run_on_a_site_s_ground_finds_it_while_it_runs(tmp_path):
    """A user's scenario on a ground twice as stiff as the machine file's (``[base]``), run
    through the FMUs with the design that identifies the ground: by the end of the paper cycle
    the unit's k_b and c_b are within 10 % of the site's (the issue's bound; measured 0.6 % and
    0.6 %, at the run's default conditioning, the study's 1:3 Hz: the identification reads its
    own 10/20 Hz signal path, and over sixteen seeds c_b ends within 10 % in fourteen, as at
    10:20 Hz; on a path shared with the seat's conditioning it ended 12 % off, and within 10 % in
    eight of sixteen seeds, models/README.md §4.3), while the same run without identification
    keeps the file's values."""
    machine = load_machine()
    k_b, c_b = 2.0 * machine.base.k_b, 2.0 * machine.base.c_b
    site = write_site_scenario(tmp_path, 2.0)
    estimates = {}
    for design in ("selective_coupled_ground", "selective_coupled"):
        out = tmp_path / design
        assert main(["run", str(site), "--design", design, "--out", str(out)]) == 0
        signals = read_run(out).signals
        estimates[design] = (signals["k_b_est"].iloc[-1], signals["c_b_est"].iloc[-1])
    k_est, c_est = estimates["selective_coupled_ground"]
    assert abs(k_est / k_b - 1.0) <= 0.1 and abs(c_est / c_b - 1.0) <= 0.1
    assert estimates["selective_coupled"] == (machine.base.k_b, machine.base.c_b)


def test_a_machine_the_plant_cannot_integrate_is_said_so(tmp_path, capsys):
    """A machine file whose boom valve lag (0.1 ms, within its declared range) is below what
    the plant's 0.5 ms RK4 sub-step resolves: the run's signals stay finite, and ``run`` says
    how many steps the plant held its state and from when, as ``run.json`` records it; the
    shipped machine's run has no such note."""
    fast = tmp_path / "fast_valves.toml"
    text = DEFAULT_MACHINE.read_text()
    assert "valve_lag = [0.08, 0.08, 0.06]" in text
    fast.write_text(text.replace("valve_lag = [0.08, 0.08, 0.06]",
                                 "valve_lag = [0.0001, 0.08, 0.06]"))
    out = tmp_path / "run"
    assert main(["run", SCENARIO, "--machine", str(fast), "--backend", "direct",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    run = read_run(out)
    held = (run.signals["plant_status"].to_numpy().astype(int) & 2) != 0
    assert held.any() and np.isfinite(run.signals.select_dtypes("number").to_numpy(float)).all()
    first = float(run.signals["t"].to_numpy()[np.flatnonzero(held)[0]])
    note = (f"the plant held its state (its integration left the finite range: the machine's"
            f" parameters ask for dynamics its 0.5 ms sub-step cannot resolve) on"
            f" {held.sum()} of {held.size} steps, from t = {first:g} s (plant_status 2)")
    assert run.meta["plant_notes"] == [note] and f"  plant: {note}" in printed
    assert main(["run", SCENARIO, "--backend", "direct", "--out", str(tmp_path / "ok")]) == 0
    assert "plant_notes" not in read_run(tmp_path / "ok").meta
    # the report says so, and a benchmark does not score such a case
    assert main(["report", str(out)]) == 0
    assert f"| plant | {note} |" in (out / "report" / "report.md").read_text()
    scenario = tmp_path / "impact_fast_valves.toml"
    text = scenario_path(SCENARIO).read_text()
    assert 'machine = "sk135sr5"' in text
    scenario.write_text(text.replace('machine = "sk135sr5"', f'machine = "{fast.name}"'))
    row = safe_case_row(Case(str(scenario), "selective_ext"))
    assert row["status"] == "failed" and note in row["error"], row["error"]
