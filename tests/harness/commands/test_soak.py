"""``salient-seat soak`` end to end on a short run (the full run is ``--hours 10``): it takes the
FMU from the build cache, compiles the C driver in a temporary folder it removes, and prints the
figures and a verdict against its documented limits."""

from __future__ import annotations

import json
import tempfile

import pytest

from harness.cli import main
from harness.commands.soak import RSS_SLACK_KB, TIME_RATIO_LIMIT, soak_steps, summary, verdict


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    root = tmp_path_factory.mktemp("soak")
    private = root / "tmp"
    private.mkdir()
    saved, tempfile.tempdir = tempfile.tempdir, str(private)
    try:
        code = main(["soak", "--hours", "0.02", "--every", "600", "--chunk", "3600",
                     "--json", str(root / "soak.json")])
    finally:
        tempfile.tempdir = saved
    figures = json.loads((root / "soak.json").read_text())
    assert code == (1 if verdict(figures) else 0)  # time per step depends on the machine's load
    assert list(private.iterdir()) == []  # the unpacked FMU and the driver are gone
    return figures


def test_soak_command_reports_exact_checkpoints(figures):
    assert figures["steps"] == 14_400 and figures["checkpoints"] == 24
    assert figures["checkpoints_bit_identical"] and figures["max_abs_diff_vs_step_runner"] == 0
    assert figures["simulate_steps"] == 14_400
    assert figures["max_normalised_diff_vs_simulate"] <= 1e-12
    assert figures["chunks"] == 4 and figures["subnormal_x_max"] == 0


def test_soak_prints_a_verdict_line(figures):
    steady = figures | {"ns_per_step_last_over_first": 1.0}  # timing is the machine's, not ours
    lines = summary(steady)
    assert lines[-1].startswith("soak: PASS") and verdict(steady) == []
    assert lines[1].startswith("  drift: 24 checkpoints bit-identical")
    assert f"limit +{RSS_SLACK_KB} kB" in lines[2] and f"limit {TIME_RATIO_LIMIT:g}" in lines[3]


@pytest.mark.parametrize(("change", "expected"), [
    ({"checkpoints_bit_identical": False, "max_abs_diff_vs_step_runner": 1e-15},
     "checkpoints differ from the compiled step"),
    ({"max_normalised_diff_vs_simulate": 1e-9}, "Python reference differs by 1e-09"),
    ({"rss_kb_end": "grow"}, f"memory grew {RSS_SLACK_KB + 1} kB"),
    ({"ns_per_step_last_over_first": 1.5}, "time per step grew 1.5×"),
    ({"subnormal_x_max": 2}, "2 subnormal states"),
])
def test_each_exceeded_limit_fails_the_soak(figures, change, expected):
    changed = figures | {"ns_per_step_last_over_first": 1.0} | change
    if change.get("rss_kb_end") == "grow":
        changed["rss_kb_end"] = figures["rss_kb_first_chunk"] + RSS_SLACK_KB + 1
    assert any(expected in reason for reason in verdict(changed)), verdict(changed)
    assert summary(changed)[-1].startswith("soak: FAIL: ")


@pytest.mark.parametrize(("options", "expected"), [
    (["--hours", "inf"], "--hours inf: expected a positive, finite number of hours"),
    (["--hours", "nan"], "--hours nan: expected a positive, finite number of hours"),
    (["--hours", "0"], "--hours 0: expected a positive, finite number of hours"),
    (["--hours", "1e300"], "--hours 1e+300: expected at most 1.28e+13 hours"
     " (9223372036854775807 steps, the most the C master counts)"),
    (["--hours", "0.002"], "--hours 0.002 (7.2 s, 1440 steps): shorter than one output"
     " checkpoint interval (--every 6000 steps = 30 s); expected --hours of at least 0.008334,"
     " or a smaller --every"),
    (["--hours", "1e-9"], "--hours 1e-09 (0 s, 0 steps): shorter than one output checkpoint"
     " interval (--every 6000 steps = 30 s); expected --hours of at least 0.008334, or a"
     " smaller --every"),
    (["--hours", "0.02", "--every", "20000", "--chunk", "3600"], "--hours 0.02 (72 s, 14400"
     " steps): shorter than one output checkpoint interval (--every 20000 steps = 100 s)"),
    (["--hours", "0.1"], "--hours 0.1 (360 s, 72000 steps): shorter than two timed chunks"
     " (--chunk 240000 steps = 1200 s), and the verdict compares the first chunk with the last;"
     " expected --hours of at least 0.6667, or --chunk of at most 36000"),
])
def test_a_soak_too_short_or_not_finite_is_one_line_before_any_work(tmp_path, monkeypatch,
                                                                    capsys, options, expected):
    import models.fmu.build as build

    monkeypatch.setattr(build, "ensure_fmu", lambda *a, **k: pytest.fail("the soak started"))
    figures = tmp_path / "soak.json"
    assert main(["soak", *options, "--json", str(figures)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"salient-seat soak: error: {expected}"), err
    assert len(err.splitlines()) == 1 and list(tmp_path.iterdir()) == []


def test_a_soak_of_one_interval_and_two_chunks_is_long_enough():
    assert soak_steps(0.02, 600, 3600) == 14_400
    assert soak_steps(10.0, 6000, 240_000) == 7_200_000
    assert soak_steps(0.6667, 6000, 240_000) == 480_024
