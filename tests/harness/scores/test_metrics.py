"""The metrics table of a run: its rows, each score recomputed from the run's signals by its
definition, what it skips, R's independence of the pose a record starts at, and located input
errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import signal

from harness.runs import Run, empty_events, read_run
from harness.scores import spectra
from harness.scores.iso2631 import pitch_vibration
from harness.scores.lumbar import biodynamic_compression, lumbar_summary, machine_compression
from harness.scores.metrics import (
    COLUMNS,
    ScoreSettings,
    analysed_signals,
    score_run,
)
from models.machine import load_machine
from tests.helpers.feel_reference import brute_feel
from tests.helpers.synthetic_run import EVENTS, write_run
from tests.helpers.tables import metric_value as value

DT = 0.005


@pytest.fixture(scope="module")
def scored(run_dir: Path):
    """The module run's scores, computed once (``score_run``; ``metrics_table`` is its table)."""
    return score_run(read_run(run_dir))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_run(tmp_path_factory.mktemp("metrics") / "run")


def test_table_layout_and_keys(scored) -> None:
    table = scored.table
    assert list(table.columns) == COLUMNS
    keys = list(zip(table.group, table.metric, table.signal, strict=True))
    assert len(keys) == len(set(keys))
    for key in [("spectra", "R", "tau_ex1/tau1"), ("spectra", "R_mean_removed", "tau_ex1/tau1"),
                ("spectra", "R_raw", "tau_ex1/tau1"), ("spectra", "R_band", "tau_ex1/tau1"),
                ("spectra", "R_resonance_removed", "tau1"),
                ("resonance", "band_share", "seat_alpha"),
                ("resonance", "ratio_to_naive", "seat_alpha"), ("iso2631", "We_vdv", "machine"),
                ("iso2631", "comfort_rms", "seat_alpha"),
                ("feel", "soil_correlation", "seat_alpha"), ("feel", "soil_lag", "seat_alpha"),
                ("feel", "soil_gain", "seat_alpha"), ("feel", "kept", "seat_alpha"),
                ("similarity", "f1", "tau_ex1~alpha_machine"),
                ("similarity", "f1", "true_ddq1_soil~seat_alpha"),
                ("lumbar", "limit_share", "cockpit"), ("lumbar", "limit_share", "machine"),
                ("lumbar_bio", "rms_fluctuation", "cockpit")]:
        assert key in keys


def test_naive_reference_is_the_recorded_seat_acceleration(scored) -> None:
    # the naive reproduction is the nine-point derivative of the recorded omega_seat; the
    # synthetic alpha_imu column is np.gradient(omega_seat), a different stencil, whose 4–5 Hz
    # content is the same to 1 % (the stencils' responses at 4.5 Hz differ by 0.3 %); with
    # one-sided nine-point stencils at the record's ends the reference read 0.75 here
    table = scored.table
    assert value(table, "resonance", "ratio_to_naive", "alpha_imu") == pytest.approx(1.0,
                                                                                      abs=0.01)
    assert value(table, "resonance", "ratio_to_naive", "naive") == 1.0


def test_naive_reference_of_a_noisy_gyro_is_not_its_edges(tmp_path: Path) -> None:
    """With the shipped gyro's white noise (2 mrad/s) on ``omega_seat``, a second derivative of
    the same record (``np.gradient``, second order) has the naive reference's 4–5 Hz content
    to 2 %: the record's first and last samples, where a one-sided nine-point stencil
    amplifies the noise up to 28 times more than the central one, do not carry the band (they
    made it five times too large, and a naive design's own ratio 0.2)."""
    directory = write_run(tmp_path / "run")
    frame = pd.read_parquet(directory / "signals.parquet")
    rng = np.random.default_rng(11)
    frame["omega_seat"] = frame["omega_seat"] + rng.normal(0.0, 2e-3, len(frame))
    frame["alpha_imu"] = np.gradient(frame["omega_seat"].to_numpy(), DT)
    frame.to_parquet(directory / "signals.parquet", index=False)
    table = score_run(read_run(directory)).table
    assert value(table, "resonance", "ratio_to_naive", "alpha_imu") == pytest.approx(1.0,
                                                                                      abs=0.02)


def test_feel_rows_recomputed_from_the_signals(run_dir: Path, scored) -> None:
    run = read_run(run_dir)
    table = scored.table
    t = run.t
    a = run.signals["seat_alpha"].to_numpy()
    x = run.signals["true_ddq1_soil"].to_numpy()
    best = brute_feel(a, x, t)
    assert value(table, "feel", "soil_correlation", "seat_alpha") == pytest.approx(
        best.correlation, rel=1e-10)
    assert value(table, "feel", "soil_lag", "seat_alpha") == pytest.approx(best.lag)
    assert value(table, "feel", "soil_gain", "seat_alpha") == pytest.approx(best.gain, rel=1e-8)


def test_plant_truth_is_scored_as_the_exact_machine_motion(run_dir: Path, scored) -> None:
    run = read_run(run_dir)
    table = scored.table
    truth = [run.signals[c].to_numpy() for c in ("true_q1", "true_dq1", "true_ddq1")]
    C = machine_compression(*truth, run.machine.seat.point)
    assert value(table, "lumbar", "peak", "machine_truth") == pytest.approx(C.max(), rel=1e-12)
    assert value(table, "iso2631", "We_vdv", "machine_truth") == pytest.approx(
        pitch_vibration(truth[2], 1 / run.dt).vdv, rel=1e-12)


def test_biodynamic_rows_are_the_cockpit_model_on_the_command(run_dir: Path, scored) -> None:
    run = read_run(run_dir)
    table = scored.table
    command = [run.signals[c].to_numpy() for c in ("seat_theta", "seat_omega", "seat_alpha")]
    settings = ScoreSettings()
    C = biodynamic_compression(*command, settings.lumbar.cockpit_offset, 1 / run.dt)
    assert value(table, "lumbar_bio", "rms_fluctuation", "cockpit") == pytest.approx(
        lumbar_summary(C).rms_fluctuation, rel=1e-12)


def test_similarity_scores_count_the_events(scored) -> None:
    table = scored.table
    events = table[(table.metric == "events")]
    assert set(events.value) == {float(len(EVENTS))}
    assert set(events.signal) == {"tau_ex1~alpha_machine", "tau_ex1~seat_alpha",
                                  "true_ddq1_soil~seat_alpha"}


def test_missing_outputs_events_and_truth_are_noted(tmp_path: Path) -> None:
    run_dir = write_run(tmp_path / "bare", events=False)
    frame = pd.read_parquet(run_dir / "signals.parquet")
    frame[["t", "q1", "q2", "q3", "q4"]].to_parquet(run_dir / "signals.parquet", index=False)
    scores = score_run(read_run(run_dir))
    text = " ".join(scores.notes)
    assert "no F_x/F_y" in text and "no omega_seat" in text and "no seat command" in text
    assert "no true_ddq1_soil column" in text and "soil-feel scores are skipped" in text
    assert scores.table.empty


# --- R read from records that start at other poses of the same cycle -------------------------

PERIOD = 20.0
#: The cycle's force events (s into the cycle): a dig, the payload's dump, a touch.
DIG, DUMP, TOUCH = (4.0, 5.5), (12.0, 13.0), (16.0, 17.0)


def _burst(c: np.ndarray, span: tuple[float, float]) -> np.ndarray:
    x = np.clip((c - span[0]) / (span[1] - span[0]), 0.0, 1.0)
    return np.sin(np.pi * x) ** 2


def _ramp(c: np.ndarray, span: tuple[float, float]) -> np.ndarray:
    x = np.clip((c - span[0]) / (span[1] - span[0]), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def cycle_frame(cycles: int = 3) -> pd.DataFrame:
    """An exactly periodic machine cycle: smooth attachment motion, a dig, the payload carried
    to a dump, a light touch of the ground."""
    machine = load_machine()
    t = np.arange(round(cycles * PERIOD / DT)) * DT
    c = np.mod(t, PERIOD)
    rng = np.random.default_rng(1)
    q = np.tile(np.asarray(machine.base.q_nominal), (t.size, 1))
    for k in range(1, 4):
        for h in range(1, 4):
            q[:, k] += 0.15 / h * np.sin(2 * np.pi * h * t / PERIOD + rng.uniform(0, 6))
    q[:, 0] += 1e-3 * np.sin(2 * np.pi * 7 * t / PERIOD)
    payload = 400.0 * _ramp(c, DIG) * (1.0 - _ramp(c, DUMP))
    frame = pd.DataFrame({"t": t, **{f"q{k + 1}": q[:, k] for k in range(4)}})
    frame["F_x"] = -30e3 * _burst(c, DIG) - 8e3 * _burst(c, TOUCH)
    frame["F_y"] = 20e3 * _burst(c, DIG) + 5e3 * _burst(c, TOUCH) - 9.81 * payload
    return frame


def r_from(frame: pd.DataFrame, start: float, settings: ScoreSettings) -> float:
    k = round(start / DT)
    window = frame.iloc[k: k + round(PERIOD / DT)].reset_index(drop=True)
    a = analysed_signals(Run(window, empty_events(), load_machine(), {}), settings, [])
    return spectra.band_ratio(a.tau_ex1, a.tau1, DT)


def test_r_does_not_move_with_the_pose_the_record_starts_at() -> None:
    # one whole cycle starting at another pose holds the same motion and forces, so the
    # reading may not move; starts inside a force event cut that event in two and are left out
    frame = cycle_frame()
    starts = [PERIOD + s for s in np.arange(0.0, PERIOD, 2.0)
              if not any(a - 0.5 <= s <= b + 0.5 for a, b in (DIG, TOUCH))]
    assert len(starts) == 7
    readings = np.array([r_from(frame, s, ScoreSettings()) for s in starts])
    assert np.max(np.abs(readings / readings[0] - 1.0)) < 0.01
    # without the edge extension the zero-phase filter rings from the record's edges
    bare = np.array([r_from(frame, s, ScoreSettings(edge_pad_s=0.0)) for s in starts])
    assert np.max(np.abs(bare / bare[0] - 1.0)) > 0.02


def test_windowed_2_to_3_hz_ratio_is_the_detrended_hann_reading(scored) -> None:
    scores = scored
    a = scores.analysed
    n = a.t.size
    w = signal.windows.hann(n, sym=False)
    f = np.fft.rfftfreq(n, DT)
    band = (f >= 2.0) & (f <= 3.0)

    def spectrum(x: np.ndarray) -> np.ndarray:
        return np.abs(np.fft.rfft(signal.detrend(x) * w))

    expected = spectrum(a.tau_ex1)[band].sum() / spectrum(a.tau1)[band].sum()
    assert value(scores.table, "spectra", "R_band", "tau_ex1/tau1") == pytest.approx(
        expected, rel=1e-12)


def test_a_single_run_states_its_load_relative_to_naive(scored) -> None:
    from harness.scores.lumbar import cockpit_compression

    scores = scored
    table = scores.table
    assert value(table, "iso2631", "rms_ratio_to_naive", "seat_alpha") == pytest.approx(
        value(table, "iso2631", "We_rms", "seat_alpha") / value(table, "iso2631", "We_rms",
                                                                 "machine"), rel=1e-12)
    assert value(table, "iso2631", "vdv_ratio_to_naive", "seat_alpha") == pytest.approx(
        value(table, "iso2631", "We_vdv", "seat_alpha") / value(table, "iso2631", "We_vdv",
                                                                 "machine"), rel=1e-12)
    replayed = cockpit_compression(*scores.analysed.reference_motion)
    assert value(table, "lumbar", "ratio_to_naive", "cockpit") == pytest.approx(
        value(table, "lumbar", "rms_fluctuation", "cockpit")
        / lumbar_summary(replayed).rms_fluctuation, rel=1e-12)
    bio = biodynamic_compression(*scores.analysed.reference_motion,
                                 ScoreSettings().lumbar.cockpit_offset, 1 / DT)
    assert value(table, "lumbar_bio", "ratio_to_naive", "cockpit") == pytest.approx(
        value(table, "lumbar_bio", "rms_fluctuation", "cockpit")
        / lumbar_summary(bio).rms_fluctuation, rel=1e-12)
