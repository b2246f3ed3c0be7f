"""``salient-seat main`` end to end (on the 10 s ``bucket_impact`` instead of the 40 s default):
its run equals a direct-backend run of the same scenario, its decomposition equals the closed
form of the bucket force's moment, its metrics equal numbers recomputed here from its signals,
its ``run.json`` has every field ``run``'s has, and it prints the report's table of the
study's numbers."""

from __future__ import annotations

import contextlib
import io
import json
import shutil

import numpy as np
import pandas as pd
import pytest

import harness.report.run_report as run_report
from harness.cli import main
from harness.designs import select_design
from harness.report.study import STUDY
from harness.runs import read_run
from harness.scenario import load_scenario
from harness.simulation.direct import run_direct
from models.fmu.registry import unit_model
from tests.helpers.files import tree
from tests.helpers.tables import assert_signals_close, metric_value

SCENARIO = "bucket_impact"
FIELDS = {"scenario", "scenario_file", "duration", "design", "designs_file", "parameters",
          "machine", "n", "dt", "backend", "wall_time_s"}


PRINTED: dict[str, str] = {}


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    out = tmp_path_factory.mktemp("main")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["main", "--scenario", SCENARIO, "--out", str(out)]) == 0
    PRINTED[str(out)] = printed.getvalue()
    return out


def test_main_writes_a_run_a_decomposition_and_a_report(outputs):
    assert sorted(p.name for p in outputs.iterdir()) == [".salient-seat", "decomposition.parquet",
                                                         "report", "run"]
    assert {"report.md", "report.html", "metrics.csv"} <= {p.name for p in
                                                          (outputs / "report").iterdir()}
    meta = json.loads((outputs / "run" / "run.json").read_text())
    assert set(meta) >= FIELDS
    assert (meta["scenario"], meta["design"], meta["backend"]) == (SCENARIO, "selective_ext",
                                                                   "fmu")
    assert meta["fmi_version"] == 2
    assert meta["duration"] == 10.0 and meta["wall_time_s"] > 0


def test_main_run_equals_a_direct_run_of_the_same_scenario(outputs):
    run = read_run(outputs / "run")
    scenario = load_scenario(SCENARIO)
    design = select_design(unit_model("SalientSeat", scenario.machine), "selective_ext")
    direct = run_direct(scenario, design.parameters)
    assert_signals_close(direct.signals, run.signals)
    pd.testing.assert_frame_equal(run.events, direct.events)


def test_the_decomposition_holds_the_bucket_force_moment_of_its_states(outputs):
    """tau_ex1 = −J_1ᵀF with J_1 = ∂p_tip/∂q_1 = (−y_tip, x_tip) for a chain pivoting at the
    origin: tau_ex1 = y_tip·F_x − x_tip·F_y, the tip from the link vectors (forward
    kinematics written here)."""
    table = pd.read_parquet(outputs / "decomposition.parquet")
    machine = read_run(outputs / "run").machine
    q = table[[f"q{k}" for k in range(1, 5)]].to_numpy()
    phi = np.cumsum(q, axis=1)
    tip = np.zeros((len(table), 2))
    for i, link in enumerate(machine.links):
        c, s = np.cos(phi[:, i]), np.sin(phi[:, i])
        tip += np.column_stack([c * link.a[0] - s * link.a[1], s * link.a[0] + c * link.a[1]])
    expected = tip[:, 1] * table["F_x"] - tip[:, 0] * table["F_y"]
    scale = np.abs(expected).max()
    assert scale > 1e4  # the bucket hits the ground: a real moment
    np.testing.assert_allclose(table["tau_ex1"], expected, rtol=0, atol=1e-9 * scale)


def test_the_metrics_are_the_signals_numbers(outputs):
    metrics = pd.read_csv(outputs / "report" / "metrics.csv")
    run = read_run(outputs / "run")

    def value(group: str, metric: str, signal: str) -> float:
        return metric_value(metrics, group, metric, signal)

    # the 4–5 Hz share of the seat command's 0–6 Hz amplitude (mean removed)
    x = run.signals["seat_alpha"].to_numpy()
    amplitude = np.abs(np.fft.rfft(x - x.mean()))
    f = np.arange(amplitude.size) / (x.size * 0.005)
    share = amplitude[(f >= 4) & (f <= 5)].sum() / amplitude[f <= 6].sum()
    assert value("resonance", "band_share", "seat_alpha") == pytest.approx(share, rel=1e-9)
    # the events are the runs of the plant's contact flag (gaps under 0.25 s merged)
    flag = run.signals["ground_contact"].to_numpy()
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flag.astype(int), [0]])))
    starts, ends = run.t[edges[::2]], run.t[edges[1::2] - 1]
    merged = [[starts[0], ends[0]]]
    for a, b in zip(starts[1:], ends[1:], strict=True):
        if a - merged[-1][1] < 0.25:
            merged[-1][1] = b
        else:
            merged.append([a, b])
    assert value("similarity", "events", "tau_ex1~seat_alpha") == len(merged) == 1
    np.testing.assert_allclose(run.events[["t_start", "t_end"]].to_numpy(), merged)


def test_main_refuses_an_fmi_version_it_cannot_run_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "main"
    assert main(["main", "--scenario", SCENARIO, "--fmi-version", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--fmi-version 1: expected one of 2, 3" in err, err
    assert not out.exists()


def test_main_prints_the_report_s_study_table(outputs):
    """The printed headline is the report's study table, row for row, and so is the table in
    report.md; what a 10 s impact cannot give (a dump step) says so."""
    rows = pd.read_csv(outputs / "report" / "study.csv", keep_default_na=False)
    printed = PRINTED[str(outputs)]
    report = (outputs / "report" / "report.md").read_text()
    assert list(rows["score"]) == [r.label for r in STUDY]
    for label, ours, theirs in rows.itertuples(index=False):
        line = f"  {label}: {ours}" + (f" (study: {theirs})" if theirs else "")
        assert line in printed.splitlines()
        assert f"| {label} | {ours} | {theirs} |" in report
    by_label = dict(zip(rows["score"], rows["this run"], strict=True))
    assert by_label["dump: step in the paper-band tau_ex1 (kN·m)"] == "not computed"  # no dump
    run = read_run(outputs / "run")
    force = np.hypot(run.signals["true_F_soil_x"], run.signals["true_F_soil_y"]).max()
    assert by_label["dig peak: the soil's force on the bucket (kN)"] == f"{force / 1e3:.1f}"


def test_an_interrupted_main_leaves_the_earlier_folder_whole(outputs, tmp_path, monkeypatch):
    """Ctrl-C (or SIGTERM) while main writes its report, over an earlier main's folder: the
    folder is the earlier one, byte for byte (no new run beside the old report), and nothing
    of the new one is left beside it."""
    out = tmp_path / "main"
    shutil.copytree(outputs, out)
    before = tree(out)

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_report, "build_report", interrupted)
    assert main(["main", "--scenario", SCENARIO, "--design", "naive", "--out", str(out)]) == 130
    assert tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["main"]
