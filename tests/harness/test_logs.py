"""Log replay input: what is repaired (and how exactly), what is refused (and where)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from harness.logs import MAX_GAP_S, log_record
from harness.signals import SignalFileError


def log(rate: float = 200.0, seconds: float = 4.0, jitter: float = 0.0) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    t = np.arange(int(seconds * rate)) / rate
    t = t + jitter * rng.uniform(-0.5, 0.5, t.size) / rate
    frame = pd.DataFrame({"t": t})
    for k, (a, w) in enumerate([(0.001, 2.0), (0.2, 0.5), (0.3, 0.7), (0.4, 0.9)], start=1):
        frame[f"q{k}"] = a * np.sin(w * t) + 0.1 * k
    frame["F_x"] = 1e3 * t
    frame["F_y"] = -2e3 * t
    frame["omega_seat"] = 0.01 * np.cos(3.0 * t)
    return frame


def test_a_clean_200hz_log_is_used_unchanged():
    frame = log()
    rec = log_record(frame, 4)
    np.testing.assert_array_equal(rec.t, frame["t"].to_numpy())
    np.testing.assert_array_equal(rec.u[:, 4], frame["F_x"].to_numpy())
    assert rec.notes == ()


def test_short_nan_gap_is_bridged_linearly_and_reported():
    frame = log()
    frame.loc[100:110, "F_x"] = np.nan  # 11 samples = 60 ms between good neighbours
    rec = log_record(frame, 4)
    # F_x is linear in t, so linear interpolation restores it exactly
    np.testing.assert_allclose(rec.u[:, 4], 1e3 * rec.t, rtol=1e-12)
    assert any("F_x" in note and "bridged 1" in note for note in rec.notes)


def test_long_nan_gap_is_refused_with_its_span():
    frame = log()
    frame.loc[100:140, "q2"] = np.nan
    with pytest.raises(SignalFileError, match=r"column 'q2': gap of non-finite values from"
                       r" t = 0\.5 s to 0\.7 s"):
        log_record(frame, 4, "rec.csv")


def test_gap_at_the_start_is_refused():
    frame = log()
    frame.loc[0:2, "omega_seat"] = np.nan
    with pytest.raises(SignalFileError, match="at the start of the log"):
        log_record(frame, 4)


@pytest.mark.parametrize("rate", [100.0, 1000.0])
def test_other_rates_are_resampled_to_200hz(rate):
    frame = log(rate)
    rec = log_record(frame, 4)
    assert np.allclose(np.diff(rec.t), 0.005)
    # slow content survives the resampling (the q2 sine at 0.5 rad/s)
    np.testing.assert_allclose(rec.u[50:-50, 1], 0.2 * np.sin(0.5 * rec.t[50:-50]) + 0.2,
                               atol=1e-5)
    assert any("resampled" in note for note in rec.notes)


def test_jittered_timestamps_are_resampled():
    rec = log_record(log(jitter=0.3), 4)
    assert np.allclose(np.diff(rec.t), 0.005)
    np.testing.assert_allclose(rec.u[:, 4], 1e3 * rec.t, rtol=1e-9)


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda f: f.drop(columns=["omega_seat"]), "missing column 'omega_seat'"),
        (lambda f: f.assign(t=f.t.where(f.index != 30, f.t[29])), "times must increase"),
        (lambda f: f[(f.t < 1.0) | (f.t > 1.0 + 2 * MAX_GAP_S)],
         "no samples from t = 0.995 s to 1.205 s"),
        (lambda f: f.iloc[::10], "sampled at 20 Hz"),
    ],
)
def test_refusals_name_the_file_and_the_column(mutate, expected):
    with pytest.raises(SignalFileError) as info:
        log_record(mutate(log()).reset_index(drop=True), 4, "rec.parquet")
    assert "rec.parquet" in str(info.value) and expected in str(info.value)


def test_missing_rows_are_bridged_like_nan_gaps_and_listed():
    frame = log()
    holes = [(200, 206), (400, 401), (700, 719)]  # 35 ms, 10 ms and 0.1 s without rows
    keep = np.ones(len(frame), dtype=bool)
    for a, b in holes:
        keep[a:b] = False
    rec = log_record(frame[keep].reset_index(drop=True), 4, "rec.csv")
    np.testing.assert_allclose(rec.t, frame["t"].to_numpy(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.u[:, 4], 1e3 * rec.t, rtol=1e-12)  # F_x is linear in t
    original = frame.to_numpy()[keep]
    on_rows = np.isin(np.round(rec.t / 0.005), np.round(original[:, 0] / 0.005))
    np.testing.assert_array_equal(rec.u[on_rows], original[:, 1:])  # recorded rows untouched
    note = next(n for n in rec.notes if "hole" in n)
    assert "bridged 3 hole(s)" in note and "(26 samples)" in note
    assert "t = 0.995 … 1.03 s, 1.995 … 2.005 s, 3.495 … 3.595 s" in note


def test_missing_rows_in_a_100hz_log_are_bridged_before_resampling():
    frame = log(rate=100.0)
    rec = log_record(frame.drop(index=range(150, 153)).reset_index(drop=True), 4)
    assert np.allclose(np.diff(rec.t), 0.005)
    np.testing.assert_allclose(rec.u[:, 4], 1e3 * rec.t, rtol=1e-9)
    assert any("hole" in note for note in rec.notes)
    assert any("resampled from uniform 100 Hz" in note for note in rec.notes)


def test_a_hole_longer_than_the_limit_is_refused_with_its_times():
    frame = log().drop(index=range(300, 330)).reset_index(drop=True)  # 0.155 s without rows
    with pytest.raises(SignalFileError, match=r"rec\.csv: column 't': no samples from"
                       r" t = 1\.495 s to 1\.65 s \(0\.155 s, longer than the 0\.1 s"):
        log_record(frame, 4, "rec.csv")


@pytest.mark.parametrize(("mutate", "expected"), [
    (lambda f: f.assign(t=f.t.where(f.index != 30, f.t[29])),
     "times must increase, but t = 0.145 s is followed by t = 0.145 s"),
    (lambda f: f.assign(t=f.t.where(f.index != 40, np.nan)),
     "expected finite times, found nan after t = 0.195 s"),
    (lambda f: f.assign(t=f.t.where(f.index != 50, f.t[50] - 0.004)),
     "a step of 0.001 s after t = 0.245 s"),
    (lambda f: f.assign(q3=f.q3.where(f.index != 60, "x")), "column 'q3': expected numbers"),
])
def test_every_refusal_gives_a_time_not_a_row(mutate, expected):
    with pytest.raises(SignalFileError) as info:
        log_record(mutate(log()), 4, "rec.csv")
    assert expected in str(info.value) and "row" not in str(info.value), info.value


def test_signal_tables_name_the_time_of_a_bad_sample():
    from harness.signals import finite_values, uniform_period

    frame = log()
    frame.loc[123, "q2"] = np.inf
    with pytest.raises(SignalFileError, match=r"column 'q2': expected finite numbers, found inf"
                       r" at t = 0\.615 s \(1 such samples\)"):
        finite_values(frame, ["q2"], "s.parquet")
    t = frame["t"].to_numpy().copy()
    t[80:] += 0.002
    with pytest.raises(SignalFileError, match=r"the step after t = 0\.395 s is 0\.007 s"):
        uniform_period(t, "s.parquet")


def test_joints_beyond_the_machine_are_refused_with_the_machine_s_links():
    # a 4-joint log replayed on a 3-link machine would silently drop q4
    with pytest.raises(SignalFileError) as info:
        log_record(log(), 3, "four.csv")
    assert str(info.value).startswith(
        "four.csv: column q4 of joints beyond the machine's 3 links (expected q1 … q3)")
    assert log_record(log().drop(columns="q4"), 3).u.shape[1] == 3 + 3
