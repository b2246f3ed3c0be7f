"""The co-simulation harness: both backends agree, the FMI 3.0 FMUs give the FMI 2.0 run bit for
bit through the same master, logs replay, failures leave nothing behind."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

from harness.cli import main
from harness.errors import CosimError
from harness.runs import read_run
from harness.scenario import load_scenario
from harness.signals import seat_input_columns
from harness.simulation.direct import run_direct, run_seat
from harness.simulation.fmpy_master import run_fmu
from models.fmu.registry import unit_model
from models.machine import load_machine
from tests.helpers.machines import write_site_scenario
from tests.helpers.tables import assert_signals_close

SCENARIO = "bucket_impact"


@pytest.fixture(scope="module")
def fmus(default_fmus):
    return default_fmus


@pytest.fixture(scope="module")
def both(fmus):
    scenario = load_scenario(SCENARIO)
    design = {"w_ext": 1.0, "w_acc[2]": 1.0}
    return (run_direct(scenario, design),
            run_fmu(scenario, design, fmus["ExcavatorPlant"], fmus["SalientSeat"]))


def test_fmu_and_direct_backends_give_the_same_signals(both):
    direct, fmu = both
    assert_signals_close(direct.signals, fmu.signals)
    pd.testing.assert_frame_equal(direct.events, fmu.events)


def test_the_fmu_backend_runs_the_counterfactual_twin(both):
    """The fmpy master's second plant instance (soil off, the run's commands) gives the soil's
    columns: exactly 0 before the bucket first touches the ground, the soil's share after."""
    _, fmu = both
    s = fmu.signals
    before = s["t"] < fmu.events["t_start"].min()
    assert before.sum() > 500
    assert (s.loc[before, ["true_ddq1_soil", "true_q1_soil"]] == 0.0).all().all()
    assert np.abs(s.loc[~before, "true_ddq1_soil"]).max() > 0.1
    np.testing.assert_allclose(s["true_ddq1_rest"] + s["true_ddq1_soil"], s["true_ddq1"],
                               rtol=0, atol=1e-15 * np.abs(s["true_ddq1"]).max())


def test_fmi3_fmus_give_the_fmi2_run_bit_for_bit(both, unit_fmu):
    """The same master through fmpy's FMU3Slave: the FMI 3.0 FMUs are the FMI 2.0 FMUs' C
    behind the other entry points, so every column (plant, twin, seat) is the same double."""
    _, fmi2 = both
    fmi3 = run_fmu(load_scenario(SCENARIO), {"w_ext": 1.0, "w_acc[2]": 1.0},
                   unit_fmu("ExcavatorPlant", 3), unit_fmu("SalientSeat", 3))
    assert (fmi2.meta["fmi_version"], fmi3.meta["fmi_version"]) == (2, 3)
    pd.testing.assert_frame_equal(fmi3.signals, fmi2.signals, check_exact=True)
    pd.testing.assert_frame_equal(fmi3.events, fmi2.events, check_exact=True)
    assert np.abs(fmi3.signals["true_ddq1_soil"]).max() > 0.1  # the twin ran in FMI 3.0 too
    assert fmi3.signals["seat_alpha"].abs().max() > 0.01


def test_fmus_of_two_fmi_versions_are_not_mixed_in_one_run(fmus, unit_fmu):
    with pytest.raises(CosimError, match=r"ExcavatorPlant FMI 2\.0, .*SalientSeat FMI 3\.0"):
        run_fmu(load_scenario(SCENARIO), {}, fmus["ExcavatorPlant"], unit_fmu("SalientSeat", 3))


def test_signal_table_has_the_spec_columns(both):
    direct, _ = both
    n = 4
    expected = ["t", *[f"q{k}" for k in range(1, n + 1)], "F_x", "F_y", "omega_seat",
                *[f"tau{k}" for k in range(1, n + 1)], *[f"tau_ex{k}" for k in range(1, n + 1)],
                "seat_alpha", "seat_omega", "seat_theta", "alpha_total", "alpha_imu", "status",
                *[f"true_q{k}" for k in range(1, n + 1)],
                *[f"true_ddq{k}" for k in range(1, n + 1)],
                "true_F_x", "true_F_y", "true_payload", "true_ddq1_soil", "true_ddq1_rest",
                "true_q1_soil", "plant_status"]
    assert set(expected) <= set(direct.signals.columns)
    assert np.allclose(np.diff(direct.signals["t"]), 0.005)
    assert set(direct.events["kind"]) <= {"ground_contact", "dump"}


def test_seat_outputs_equal_the_python_reference_of_the_step(both):
    """The in-process compiled seat equals CasADi's own evaluation of the same step."""
    direct, _ = both
    machine = load_machine()
    u = direct.signals[seat_input_columns(machine.n)].to_numpy()[:1500]
    unit = unit_model("SalientSeat", machine)
    overrides = {"w_ext": 1.0, "w_acc[2]": 1.0}
    reference = unit.simulate(u, unit.parameter_vector(overrides))
    compiled = run_seat(machine, u, overrides).to_numpy()
    np.testing.assert_allclose(compiled, reference, rtol=0, atol=1e-12 * np.abs(reference).max())


def test_log_replay_with_a_gap_equals_the_seat_on_the_repaired_log(tmp_path, both):
    direct, _ = both
    log = direct.signals[["t", "q1", "q2", "q3", "q4", "F_x", "F_y", "omega_seat"]].copy()
    log.loc[300:305, "F_x"] = np.nan
    path = tmp_path / "recorded.csv"
    log.to_csv(path, index=False)
    out = tmp_path / "replay"
    assert main(["run", "--log", str(path), "--design", "selective_ext", "--out", str(out)]) == 0
    run = read_run(out)
    repaired = log.copy()
    repaired["F_x"] = repaired["F_x"].interpolate()
    expected = run_seat(load_machine(), repaired.drop(columns="t").to_numpy(),
                               {"w_ext": 1.0, "source_mode": 0})
    np.testing.assert_allclose(run.signals["seat_alpha"], expected["seat_alpha"], atol=1e-9)
    assert any("bridged" in note for note in run.meta["log_notes"])


def test_a_bad_scenario_leaves_no_output(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('machine = "sk135sr5"\nduration = 5.0\ncolour = "red"\n')
    out = tmp_path / "run"
    assert main(["run", str(bad), "--backend", "direct", "--out", str(out)]) == 2
    assert "unknown key 'colour'" in capsys.readouterr().err
    assert not out.exists() and not any(tmp_path.glob(".run.*"))


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_errors_carry_the_fmus_log(unit_fmu, version):
    scenario = load_scenario(SCENARIO)
    with pytest.raises(CosimError) as info:
        run_fmu(scenario, {"cond_pass_hz": 500.0}, unit_fmu("ExcavatorPlant", version),
                unit_fmu("SalientSeat", version))
    text = str(info.value)
    assert "SalientSeat: initialisation failed" in text, text
    assert "'cond_pass_hz' = 500 is outside its range [0.01, 90]" in text, text


def test_run_command_writes_metadata(tmp_path, fmus, monkeypatch):
    out = tmp_path / "run"
    assert main(["run", SCENARIO, "--backend", "direct", "--set", "cond_pass_hz=10",
                 "--set", "cond_stop_hz=20", "--out", str(out)]) == 0
    meta = json.loads((out / "run.json").read_text())
    assert meta["parameters"]["cond_pass_hz"] == 10.0 and meta["design"] == "selective_ext"
    assert meta["scenario"] == SCENARIO and meta["backend"] == "direct"
    signals = pd.read_parquet(out / "signals.parquet")
    assert signals["latency"].iloc[0] < 0.1  # 10 Hz conditioning: far below the 1 Hz 0.36 s


def test_a_site_s_ground_reaches_both_plant_instances_through_fmpy(tmp_path, fmus):
    """A scenario's ``[base]`` (the ground under the tracks at the site) is set on the plant
    FMU and its twin as on the direct backend's plant: the two backends agree, and the tilt at
    rest is the stiffer ground's, not the machine file's."""
    paper = load_scenario("paper_cycle")
    site = dataclasses.replace(load_scenario(write_site_scenario(tmp_path, 2.0)), duration=2.0)
    fmu = run_fmu(site, {}, fmus["ExcavatorPlant"], fmus["SalientSeat"]).signals
    direct = run_direct(site, {}).signals
    assert_signals_close(direct, fmu, ["true_q1", "true_ddq1", "true_q1_soil", "omega_seat",
                                       "seat_alpha"])
    on_file = run_direct(dataclasses.replace(site, ground=paper.ground), {}).signals
    assert fmu["true_q1"].iloc[0] / on_file["true_q1"].iloc[0] == pytest.approx(0.5, abs=0.005)
