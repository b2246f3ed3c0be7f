"""Acceptance runs: exit codes (0 pass, 1 a failed limit, 2 a configuration error), the
failing metric named, JUnit XML a CI tool can read, limits the run cannot compute, and the
shipped limits passing on the plant (paper_cycle end to end, its feel and band-stop scores
recomputed here from the cases' traces)."""

from __future__ import annotations

import re
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from harness.cli import main
from harness.scenario import scenario_path
from harness.studies.acceptance import AcceptanceError, acceptance_limits
from harness.studies.bench import Case, read_traces
from tests.helpers.feel_reference import band_amplitude_sum, brute_feel

SCENARIO = "bucket_impact"


def scenario_with(tmp_path, limits: str, name: str = f"{SCENARIO}_strict"):
    text = scenario_path(SCENARIO).read_text()
    text = text[: text.index("[acceptance.")] if "[acceptance." in text else text
    path = tmp_path / f"{name}.toml"
    path.write_text(text + "\n" + limits)
    return path


def shipped_limits(name: str) -> dict[str, dict[str, float]]:
    """The ``[acceptance.DESIGN]`` tables of a shipped scenario, read here with tomllib."""
    return tomllib.loads(scenario_path(name).read_text())["acceptance"]


def verdict_lines(out: str) -> dict[tuple[str, str], tuple[str, float]]:
    """``(design, limit) → (PASS/FAIL, measured)`` from the command's table."""
    found = {}
    for mark, design, limit, measured in re.findall(
            r"^(PASS|FAIL)  \S+/(\S+) +(\S+): ([-\d.e+]+|nan) ", out, re.M):
        found[(design, limit)] = (mark, float(measured))
    return found


def test_load_limits_pass_with_junit(tmp_path, capsys):
    path = scenario_with(tmp_path, "[acceptance.selective_ext]\nwe_rms_vs_naive_max = 10.0\n"
                                   "lumbar_bio_fluctuation_vs_naive_max = 10.0\n"
                                   "[acceptance.bandstop_4_5]\nresonance_vs_naive_max = 1.0\n")
    junit = tmp_path / "junit.xml"
    code = main(["accept", str(path), "--junit", str(junit), "--out", str(tmp_path / "a")])
    out = capsys.readouterr().out
    assert code == 0, out
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("name") == path.stem and suite.get("failures") == "0"
    assert int(suite.get("tests")) == 3
    assert re.search(r"^3 passed, 0 failed$", out, re.M)


def test_a_tightened_limit_fails_naming_the_metric(tmp_path, capsys):
    path = scenario_with(tmp_path, "[acceptance.selective_ext]\nresonance_vs_naive_max = 1e-6\n"
                                   "we_rms_vs_naive_max = 10.0\n")
    junit = tmp_path / "junit.xml"
    code = main(["accept", str(path), "--junit", str(junit), "--out", str(tmp_path / "a")])
    out = capsys.readouterr().out
    assert code == 1
    assert re.search(r"^FAIL .*selective_ext +resonance_vs_naive_max: [\d.e-]+ > 1e-06$", out,
                     re.M), out
    assert re.search(r"^PASS .*we_rms_vs_naive_max", out, re.M)
    failures = ET.parse(junit).getroot().findall(".//failure")
    assert len(failures) == 1 and "resonance_vs_naive" in failures[0].get("message")


def test_an_unknown_design_is_a_configuration_error_with_a_suggestion(tmp_path, capsys):
    path = scenario_with(tmp_path, "[acceptance.selective_exd]\nwe_rms_vs_naive_max = 1.0\n")
    code = main(["accept", str(path), "--out", str(tmp_path / "a")])
    err = capsys.readouterr().err
    assert code == 2
    assert "[acceptance.selective_exd]: no design named 'selective_exd'" in err
    assert "did you mean 'selective_ext'?" in err
    assert not (tmp_path / "a").exists()  # nothing ran


@pytest.mark.parametrize(("key", "suggestion"), [
    ("soil_corelation_min", "'soil_correlation_min'"),
    ("soil_lag_maxx", "'soil_lag_max'"),
    ("soil_lag", "'soil_lag_min' or 'soil_lag_max'"),
    ("we_rms_vs_naive_mx", "'we_rms_vs_naive_max'"),
])
def test_an_unknown_limit_is_an_error_naming_file_design_and_a_suggestion(tmp_path, key,
                                                                          suggestion):
    # the suggestion is a real limit name, never the unknown key itself
    path = scenario_with(tmp_path, f"[acceptance.selective_ext]\n{key} = 0.5\n")
    with pytest.raises(AcceptanceError) as info:
        acceptance_limits(str(path))
    assert (f"{path}: acceptance.selective_ext: unknown limit '{key}' (did you mean"
            f" {suggestion}?); expected SCORE_min or SCORE_max") in str(info.value)


def test_a_scenario_without_limits_is_an_error_unless_asked_for(tmp_path, capsys):
    bare = scenario_with(tmp_path, "", name="no_limits")
    assert main(["accept", str(bare), "--out", str(tmp_path / "a")]) == 2
    assert "no [acceptance.DESIGN] limits" in capsys.readouterr().err
    assert main(["accept", str(bare), "--allow-no-limits", "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "SKIP  " in out and "no acceptance limits in:" in out
    assert main(["accept", "no_such_scenario", "--out", str(tmp_path / "a")]) == 2
    assert "no such scenario file" in capsys.readouterr().err


def test_a_limit_the_run_cannot_compute_fails_and_says_why(tmp_path, capsys):
    # the boom raised instead of dropped: the bucket never touches the gravel, so the soil
    # truth is zero throughout and the command's lag behind it is undefined
    path = scenario_with(tmp_path, "[acceptance.selective_ext]\nsoil_lag_max = 0.2\n",
                         name="no_contact")
    path.write_text(path.read_text().replace("q_deg = [16.3, -78.7, -27.6]",
                                             "q_deg = [40.0, -79.8, -41.9]"))
    code = main(["accept", str(path), "--out", str(tmp_path / "a")])
    out = capsys.readouterr().out
    assert code == 1
    assert re.search(r"^FAIL .*soil_lag_max: not computed: the run has no true_ddq1_soil that"
                     r" varies \(.*a run whose bucket never touched soil\)", out, re.M), out


def test_shipped_limits_pass(accepted):
    code, out, _, _ = accepted
    assert code == 0, out
    limits = shipped_limits(SCENARIO)
    verdicts = verdict_lines("\n".join(line for line in out.splitlines()
                                       if f" {SCENARIO}/" in line))
    assert set(verdicts) == {(d, k) for d, table in limits.items() for k in table}
    assert {mark for mark, _ in verdicts.values()} == {"PASS"}


@pytest.fixture(scope="module")
def accepted(tmp_path_factory) -> tuple[int, str, object, object]:
    """``salient-seat accept`` with no scenario named: every shipped scenario's limits, with
    JUnit; its exit code, its output, its case folder and the JUnit file."""
    import contextlib
    import io

    folder = tmp_path_factory.mktemp("accepted")
    out_dir, junit = folder / "accept", folder / "junit.xml"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["accept", "--junit", str(junit), "--out", str(out_dir), "--workers", "2"])
    return code, printed.getvalue(), out_dir, junit


def test_acceptance_on_paper_cycle_end_to_end(accepted):
    """Every shipped limit of paper_cycle passes through the command (JUnit written); the
    coupled design's soil correlation, lag and gain and the band-stop's 4–5 Hz content
    relative to naive, recomputed here from the cases' traces, are the verdicts' values."""
    code, out, out_dir, junit = accepted
    assert code == 0, out
    paper = "\n".join(line for line in out.splitlines() if " paper_cycle/" in line)
    limits = shipped_limits("paper_cycle")
    expected = {(d, k) for d, table in limits.items() for k in table}
    verdicts = verdict_lines(paper)
    assert set(verdicts) == expected
    suite = next(s for s in ET.parse(junit).getroot().iter("testsuite")
                 if s.get("name") == "paper_cycle")
    assert suite.get("failures") == "0"
    assert int(suite.get("tests")) == len(expected)

    def traces(design: str):
        return read_traces(out_dir, Case("paper_cycle", design).key)

    coupled = traces("selective_coupled")
    t = coupled["t"].to_numpy()
    feel = brute_feel(coupled["seat_alpha"].to_numpy(), coupled["true_ddq1_soil"].to_numpy(), t)
    r, lag, gain = feel.correlation, feel.lag, feel.gain
    assert verdicts[("selective_coupled", "soil_correlation_min")][1] == pytest.approx(
        r, rel=1e-3)
    assert verdicts[("selective_coupled", "soil_lag_max")][1] == pytest.approx(lag, abs=1e-9)
    assert verdicts[("selective_coupled", "soil_gain_min")][1] == pytest.approx(gain, rel=1e-3)
    table = limits["selective_coupled"]
    assert r >= table["soil_correlation_min"] and lag <= table["soil_lag_max"]
    assert table["soil_gain_min"] <= gain <= table["soil_gain_max"]
    # the band-stop across 4–5 Hz: on average √2 − 1 of a flat spectrum's amplitude there
    fs = 1.0 / (t[1] - t[0])
    ratio = (band_amplitude_sum(traces("bandstop_4_5")["seat_alpha"].to_numpy(), fs)
             / band_amplitude_sum(traces("naive")["seat_alpha"].to_numpy(), fs))
    assert verdicts[("bandstop_4_5", "resonance_vs_naive_max")][1] == pytest.approx(
        ratio, rel=1e-3)
    assert abs(ratio - (np.sqrt(2) - 1)) < 0.05


def test_every_shipped_limit_passes(accepted):
    """``salient-seat accept`` with no scenario named runs every shipped scenario's limits, and
    all pass. In sand_fast_cycle, where the soil's effect is motion it prevented, the coupled
    design's soil correlation and the scaled design's W_e-weighted r.m.s. against naive are
    recomputed here from the cases' traces (numpy's correlation, the ISO weighting filter)."""
    from harness.scenario import scenario_names
    from harness.scores.iso2631 import rms, weighted

    code, out, out_dir, _ = accepted
    assert code == 0, out
    expected = sum(len(table) for name in scenario_names()
                   for table in tomllib.loads(scenario_path(name).read_text())
                   .get("acceptance", {}).values())
    assert len(re.findall(r"^PASS ", out, flags=re.MULTILINE)) == expected
    assert "FAIL" not in out

    def traces(design: str):
        return read_traces(out_dir, Case("sand_fast_cycle", design).key)

    coupled = traces("selective_coupled")
    feel = brute_feel(coupled["seat_alpha"].to_numpy(), coupled["true_ddq1_soil"].to_numpy(),
                      coupled["t"].to_numpy())
    assert feel.correlation >= 0.9 and 0.71 <= feel.gain <= 1.41
    fs = 1.0 / float(coupled["t"].iloc[1] - coupled["t"].iloc[0])
    ratio = (rms(weighted(traces("selective_coupled_scaled")["seat_alpha"].to_numpy(), fs))
             / rms(weighted(traces("naive")["seat_alpha"].to_numpy(), fs)))
    assert ratio <= 1.0


def test_skipped_scenarios_still_give_a_junit_file(tmp_path, capsys):
    # a CI job that collects the JUnit file must find one, listing what was not checked
    bare = scenario_with(tmp_path, "", name="no_limits")
    junit = tmp_path / "junit.xml"
    assert main(["accept", str(bare), "--allow-no-limits", "--junit", str(junit),
                 "--out", str(tmp_path / "a")]) == 0
    capsys.readouterr()
    root = ET.parse(junit).getroot()
    assert root.tag == "testsuites"
    (suite,) = root.findall("testsuite")
    assert (suite.get("name"), suite.get("tests"), suite.get("skipped")) == ("no_limits", "1",
                                                                             "1")
    assert suite.find("testcase/skipped").get("message").startswith("no [acceptance.DESIGN]")
    assert root.findall(".//failure") == []


@pytest.mark.parametrize(("design", "message"), [
    ("w_ext = 11.0", "design 'mine': field 'w_ext': expected a number in [-10, 10], got 11"),
    ("bandstop_low_hz = 6.0\nbandstop_high_hz = 5.0",
     "design 'mine': 'bandstop_low_hz' = 6 must be below 'bandstop_high_hz' = 5"),
])
def test_a_design_that_cannot_run_is_refused_before_anything_runs(tmp_path, capsys, design,
                                                                   message):
    """A limit's design with a value out of range or an unordered pair is a configuration error:
    exit 2 naming the file, the design and the field, with no case run and nothing written (it
    used to run every case and report the limit failed)."""
    path = scenario_with(tmp_path, "[acceptance.mine]\nsoil_correlation_min = 0.5\n")
    designs = tmp_path / "designs.toml"
    designs.write_text(f"[designs.naive]\nw_ext = 0.0\n[designs.mine]\n{design}\n")
    out = tmp_path / "a"
    assert main(["accept", str(path), "--designs", str(designs), "--out", str(out)]) == 2
    assert f"{designs}: {message}" in capsys.readouterr().err
    assert not out.exists()


def test_a_designs_file_without_naive_is_refused_before_anything_runs(tmp_path, capsys):
    path = scenario_with(tmp_path, "[acceptance.mine]\nsoil_correlation_min = 0.5\n")
    designs = tmp_path / "designs.toml"
    designs.write_text("[designs.mine]\nw_ext = 1.0\n")
    out = tmp_path / "a"
    assert main(["accept", str(path), "--designs", str(designs), "--out", str(out)]) == 2
    assert f"{designs}: needs a 'naive' design" in capsys.readouterr().err
    assert not out.exists()
