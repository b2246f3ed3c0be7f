"""The report builds from a small run directory: every figure is a real PNG, the tables list
the figures, and metrics.csv holds what the score functions compute on the same signals."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.cli import main
from harness.publish import MARKER
from harness.report.run_report import FIGURES, build_report
from harness.runs import read_run
from harness.scores import spectra
from harness.scores.lumbar import cockpit_compression, lumbar_summary
from harness.scores.metrics import metrics_table
from models.conditioning.offline import condition, lowpass_design, lowpass_zero_phase
from models.mechanics.decomposition import decompose
from tests.helpers.synthetic_run import write_run

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    run_dir = write_run(tmp_path_factory.mktemp("run") / "synthetic")
    out = run_dir / "out"
    assert main(["report", str(run_dir), "--out", str(out)]) == 0
    return run_dir, out


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    return struct.unpack(">II", data[16:24])


def test_every_figure_exists_and_is_a_real_png(report: tuple[Path, Path]) -> None:
    _, out = report
    expected = [f.file for f in FIGURES] + [
        "similarity_tau_ex1_vs_alpha_machine.png", "similarity_tau_ex1_vs_seat_alpha.png",
        "similarity_true_ddq1_soil_vs_seat_alpha.png",
    ]
    assert "soil_feel.png" in expected
    markdown = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    for name in expected:
        path = out / "figures" / name
        width, height = png_size(path)
        assert width >= 800 and height >= 400
        assert path.stat().st_size > 20_000  # drawn content, not an empty canvas
        assert f"(figures/{name})" in markdown
        assert f"src='figures/{name}'" in page
    assert [p.name for p in out.rglob(".*")] == [MARKER]  # no temporary files left behind


def odd_extension(x: np.ndarray, pad: int) -> np.ndarray:
    """``x`` with ``pad`` samples of odd reflection about each end (2·x₀ − x_k)."""
    head = 2 * x[0] - x[1: pad + 1][::-1]
    tail = 2 * x[-1] - x[-pad - 1: -1][::-1]
    return np.concatenate([head, x, tail])


def test_metrics_csv_equals_the_score_functions(report: tuple[Path, Path]) -> None:
    run_dir, out = report
    table = pd.read_csv(out / "metrics.csv")
    value = {(r.group, r.metric, r.signal): r.value for r in table.itertuples()}

    run = read_run(run_dir)
    frame, dt = run.signals, run.dt
    pad = round(2.0 / dt)  # the records are extended by 2 s before the zero-phase filter
    q = np.column_stack([odd_extension(frame[f"q{k}"].to_numpy(), pad) for k in range(1, 5)])
    states = condition(q, dt)
    F = lowpass_zero_phase(np.column_stack([odd_extension(frame[c].to_numpy(), pad)
                                            for c in ("F_x", "F_y")]), lowpass_design(fs=1 / dt))
    dec = decompose(run.machine, states.value, states.rate, states.acceleration, F)
    tau, ex = dec.tau[pad:-pad, 0], dec.tau_ex[pad:-pad, 0]
    f = np.fft.rfftfreq(tau.size, dt)
    band = f <= 6.0
    raw_ex, raw_tau = np.abs(np.fft.rfft(ex)), np.abs(np.fft.rfft(tau))
    amplitude = np.where(np.arange(f.size) == 0, 1.0, 2.0) / tau.size  # single-sided, DC once
    assert value["spectra", "R", "tau_ex1/tau1"] == pytest.approx(
        (amplitude * raw_ex)[band].sum() / (amplitude * raw_tau)[band].sum(), rel=1e-9)
    assert value["spectra", "R_raw", "tau_ex1/tau1"] == pytest.approx(
        raw_ex[band].sum() / raw_tau[band].sum(), rel=1e-9)
    centred = np.abs(np.fft.rfft(ex - ex.mean())), np.abs(np.fft.rfft(tau - tau.mean()))
    assert value["spectra", "R_mean_removed", "tau_ex1/tau1"] == pytest.approx(
        centred[0][band].sum() / centred[1][band].sum(), rel=1e-9)
    resonance = (f >= 4.0) & (f <= 5.0)
    assert value["spectra", "R_resonance_removed", "tau1"] == pytest.approx(
        (amplitude * raw_tau)[band & ~resonance].sum() / (amplitude * raw_tau)[band].sum(),
        rel=1e-9)

    alpha = frame["seat_alpha"].to_numpy()
    share = spectra.band_content(alpha, dt).share
    assert value["resonance", "band_share", "seat_alpha"] == pytest.approx(share, rel=1e-9)

    C = cockpit_compression(*(frame[c].to_numpy() for c in ("seat_theta", "seat_omega",
                                                            "seat_alpha")))
    summary = lumbar_summary(C)
    assert value["lumbar", "peak", "cockpit"] == pytest.approx(summary.peak, rel=1e-9)
    assert value["lumbar", "rms_fluctuation", "cockpit"] == pytest.approx(
        summary.rms_fluctuation, rel=1e-9)
    # the machine-side similarity finds the contact and raises no false alarm
    assert value["similarity", "precision", "tau_ex1~alpha_machine"] == 1.0
    assert value["similarity", "recall", "tau_ex1~alpha_machine"] >= 0.5
    # and every row of the file is what the metrics function computes afresh
    fresh = metrics_table(read_run(run_dir))
    assert list(fresh.metric) == list(table.metric)
    assert list(fresh.signal) == list(table.signal)
    np.testing.assert_allclose(table.value.to_numpy(float), fresh.value.to_numpy(float),
                               rtol=1e-12, atol=0)


def test_torque_sum_is_the_decomposition(report: tuple[Path, Path]) -> None:
    # tau_ex1 = −(JᵀF)_1: the bucket force's moment about the ground pivot, r_tip × F
    run_dir, _ = report
    run = read_run(run_dir)
    q = run.signals[[f"q{k}" for k in range(1, 5)]].to_numpy()[:1]
    F = np.array([[1000.0, -2000.0]])
    dec = decompose(run.machine, q, np.zeros_like(q), np.zeros_like(q), F)
    phi = np.cumsum(q[0])
    tip = sum(
        np.array([np.cos(p) * a[0] - np.sin(p) * a[1], np.sin(p) * a[0] + np.cos(p) * a[1]])
        for p, a in zip(phi, run.machine.a, strict=True)
    )
    assert dec.tau_ex[0, 0] == pytest.approx(-(tip[0] * F[0, 1] - tip[1] * F[0, 0]), rel=1e-12)


def test_a_record_without_outputs_says_what_it_skipped(tmp_path: Path) -> None:
    run_dir = write_run(tmp_path / "bare", events=False)
    frame = pd.read_parquet(run_dir / "signals.parquet")
    frame.drop(columns=["seat_theta", "seat_omega", "seat_alpha", "alpha_imu"]).to_parquet(
        run_dir / "signals.parquet", index=False)
    build_report(run_dir)
    markdown = (run_dir / "report" / "report.md").read_text()
    assert "## Not computed" in markdown
    assert "no seat command" in markdown
    assert "figure lumbar.png" not in markdown  # the machine's own lumbar curve remains
    assert "no events" in markdown


def test_bad_run_directory_is_named(tmp_path: Path) -> None:
    assert main(["report", str(tmp_path / "missing")]) == 2
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"signals\.parquet"):
        build_report(tmp_path / "empty")


def test_paper_sign_negates_the_torques_and_says_so(report: tuple[Path, Path]) -> None:
    from harness.report.run_report import figure_torques
    from harness.scores.metrics import score_run

    run = read_run(report[0])
    scores = score_run(run)
    ours = figure_torques(run, scores).axes[0]
    paper = figure_torques(run, scores, paper_sign=True).axes[0]
    for mine, theirs in zip(ours.lines, paper.lines, strict=True):
        np.testing.assert_array_equal(theirs.get_ydata(), -mine.get_ydata())
    assert "clockwise +" in paper.get_ylabel() and "paper" in paper.get_ylabel()
    assert "counter-clockwise +" in ours.get_ylabel()
