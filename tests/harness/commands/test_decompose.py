"""``salient-seat decompose`` end to end on files, and its input errors."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from harness.cli import main
from harness.decomposition_table import decomposition_columns
from models.conditioning.offline import condition
from models.machine import DEFAULT_MACHINE, load_machine
from models.mechanics.decomposition import decompose
from tests.helpers.machines import write_machine


def trajectory(samples: int = 400, h: float = 0.005) -> pd.DataFrame:
    """Analytic joint motion with exact derivatives and a force."""
    t = np.arange(samples) * h
    w = np.array([2.0, 1.1, 1.7, 2.9])
    amp = np.array([0.002, 0.3, 0.4, 0.5])
    base = np.array([0.0, 0.7, -1.7, -1.0])
    q = base + amp * np.sin(np.outer(t, w))
    dq = amp * w * np.cos(np.outer(t, w))
    ddq = -amp * w**2 * np.sin(np.outer(t, w))
    frame = pd.DataFrame({"t": t})
    for k in range(4):
        frame[f"q{k + 1}"] = q[:, k]
        frame[f"dq{k + 1}"] = dq[:, k]
        frame[f"ddq{k + 1}"] = ddq[:, k]
    frame["F_x"] = -2e4 * np.sin(t)
    frame["F_y"] = 1e4 * np.cos(t)
    return frame


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_cli_writes_every_column_and_matches_the_api(tmp_path, suffix):
    signals = trajectory()
    source = tmp_path / f"in{suffix}"
    if suffix == ".csv":
        signals.to_csv(source, index=False)
    else:
        signals.to_parquet(source)
    out = tmp_path / f"out{suffix}"
    assert main(["decompose", "--machine", str(DEFAULT_MACHINE), "--input", str(source),
                 "--output", str(out)]) == 0
    table = pd.read_csv(out) if suffix == ".csv" else pd.read_parquet(out)
    assert set(decomposition_columns(4)) <= set(table.columns)
    assert {"d_ext", "d_1_grav", "d_4_vel", "d_3_acc", "d"} <= set(table.columns)
    machine = load_machine()
    cols = lambda p: [f"{p}{k}" for k in range(1, 5)]  # noqa: E731
    ref = decompose(machine, signals[cols("q")], signals[cols("dq")], signals[cols("ddq")],
                    signals[["F_x", "F_y"]])
    rtol = 1e-12 if suffix == ".parquet" else 1e-9
    np.testing.assert_allclose(table[cols("tau")], ref.tau, rtol=rtol, atol=1e-6)
    np.testing.assert_allclose(table["P_1_3_2_1"], ref.P[:, 0, 2, 1, 1], rtol=rtol, atol=1e-6)
    np.testing.assert_allclose(table["d"], ref.tau[:, 0] - ref.M[:, 0, 0] * ref_ddq1(signals),
                               rtol=1e-9, atol=1e-6)


def ref_ddq1(signals: pd.DataFrame) -> np.ndarray:
    return signals["ddq1"].to_numpy()


def test_without_derivatives_the_paper_conditioning_makes_them(tmp_path):
    signals = trajectory(800).drop(columns=[f"{p}{k}" for p in ("dq", "ddq") for k in range(1, 5)])
    source = tmp_path / "in.parquet"
    signals.to_parquet(source)
    out = tmp_path / "out.parquet"
    assert main(["decompose", "--input", str(source), "--output", str(out)]) == 0
    table = pd.read_parquet(out)
    q = signals[[f"q{k}" for k in range(1, 5)]].to_numpy()
    states = condition(q, h=float(np.median(np.diff(signals["t"]))))
    np.testing.assert_allclose(table[[f"ddq{k}" for k in range(1, 5)]], states.acceleration,
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(table[[f"q{k}" for k in range(1, 5)]], states.value, rtol=1e-12)


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda f: f.drop(columns=["q3"]), "missing column 'q3'"),
        (lambda f: f.drop(columns=["F_y"]), "missing column 'F_y'"),
        (lambda f: f.assign(q2=np.where(f.index == 7, np.nan, f.q2)),
         "column 'q2': expected finite numbers, found nan at t = 0.035 s"),
        (lambda f: f.drop(columns=["dq1"]).assign(t=f.t.where(f.index != 50, f.t + 0.002)),
         "column 't': expected uniform sampling"),
        (lambda f: f.drop(columns=["dq1"]).head(15),
         "need at least 16 samples to condition the joint angles (or give dq and ddq columns),"
         " got 15"),
    ],
)
def test_bad_signal_files_name_file_and_column(tmp_path, capsys, mutate, expected):
    source = tmp_path / "bad.csv"
    mutate(trajectory()).to_csv(source, index=False)
    out = tmp_path / "out.csv"
    assert main(["decompose", "--input", str(source), "--output", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(source) in err and expected in err, err
    assert not out.exists()


def test_unknown_format_is_refused(tmp_path, capsys):
    source = tmp_path / "in.xlsx"
    source.write_text("t,q1\n")
    assert main(["decompose", "--input", str(source), "--output", str(tmp_path / "o.csv")]) == 2
    assert "unknown table format '.xlsx'" in capsys.readouterr().err


def test_joints_beyond_the_machine_are_refused_not_dropped(tmp_path, capsys):
    # a 4-joint record decomposed with a 3-link machine would silently lose q4
    source = tmp_path / "four_joints.csv"
    trajectory().to_csv(source, index=False)
    machine = write_machine(tmp_path, 3)
    out = tmp_path / "out.csv"
    assert main(["decompose", "--machine", str(machine), "--input", str(source),
                 "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    assert (f"{source}: columns q4, dq4, ddq4 of joints beyond the machine's 3 links"
            " (expected q1 … q3)") in err, err
    assert not out.exists()
