"""Design benchmarks: the ranking on a hand-made table, deliberately bad designs on a record
whose soil-caused seat motion is known, every score of a case recomputed from its traces,
equal conditioning, variations checked by the scenario checker, failures, resume, Dask."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pandas as pd
import pytest
from scipy import signal

from harness.cli import main, parser
from harness.commands.bench import VARIATION_FAMILIES, cases_of
from harness.designs import select_design
from harness.errors import DesignError, ScenarioError, SweepError
from harness.report.bench_report import write_bench_outputs
from harness.runs import read_run
from harness.scenario import load_scenario, scenario_path
from harness.scores.feel import feel_kept
from harness.studies.bench import (
    LOAD_SCORES,
    SOIL_ANTIPHASE,
    SOIL_CORRELATION,
    SOIL_GAIN,
    SOIL_LAG,
    Case,
    case_settings,
    check_designs,
    grid,
    has_soil_truth,
    read_traces,
    run_sweep,
    safe_case_row,
    variation_keys,
    varied_scenario,
)
from harness.studies.ranking import FEEL_FLOOR, design_summary, pareto_ranks
from models.conditioning.offline import lowpass_design
from models.fmu.registry import unit_model
from tests.helpers.feel_reference import band_amplitude_sum, brute_feel
from tests.helpers.machines import write_scenario
from tests.helpers.synthetic_run import write_run

SCENARIO = "bucket_impact"  # the shortest shipped scenario (10 s)
DT = 0.005


def hand_table() -> pd.DataFrame:
    """Two scenarios at two conditionings; per design known feel scores (correlation, lag,
    gain, anti-phase) and load relative to naive (naive's load = 1 everywhere)."""
    designs = {
        # design: (correlation, lag, gain, anti-phase, load relative to naive)
        "naive": (0.6, 0.1, 1.0, 0.0, 1.0),      # feel 0.6·0.8·1 = 0.48, load removed 0
        "keeps_all": (0.9, 0.0, 1.0, 0.0, 0.9),   # feel 0.9, removed 0.1
        "small": (0.9, 0.0, 0.25, 0.0, 0.25),     # feel 0.225, removed 0.75
        "balanced": (0.8, 0.1, 0.8, 0.0, 0.4),    # feel 0.8·0.8·0.8 = 0.512, removed 0.6
        "dominated": (0.9, 0.1, 0.8, 0.2, 0.6),   # feel 0.448, removed 0.4: below balanced
        "late": (0.9, 0.45, 0.9, 0.0, 0.3),       # feel 0.9·0.1·0.9 = 0.081 < floor
        "wrong_sign": (0.6, 0.2, 1.0, 0.55, 0.5),  # feel 0.05·0.6 = 0.03 < floor
        "nothing": (np.nan, np.nan, 0.0, np.nan, 0.0),  # no feel at all, all load removed
    }
    rows = []
    for conditioning in ("10:20 Hz", "1:3 Hz"):
        for scenario, scale in (("a", 1.0), ("b", 3.0)):
            for design, (corr, lag, gain, antiphase, load) in designs.items():
                row = {"key": f"{conditioning}{scenario}{design}", "scenario": scenario,
                       "design": design, "backend": "direct", "conditioning": conditioning,
                       "status": "ok", "error": "", "soil_truth": 1.0,
                       SOIL_CORRELATION: corr, SOIL_LAG: lag, SOIL_GAIN: gain,
                       SOIL_ANTIPHASE: antiphase}
                row |= {score: scale * load * (i + 1) for i, score in enumerate(LOAD_SCORES)}
                rows.append(row)
    rows.append({"key": "bx", "scenario": "b", "design": "balanced", "backend": "direct",
                 "conditioning": "10:20 Hz", "status": "failed", "error": "boom"})
    return pd.DataFrame(rows)


def test_ranking_on_a_hand_made_table():
    summary = design_summary(hand_table())
    assert set(summary["conditioning"]) == {"10:20 Hz", "1:3 Hz"}
    mine = summary[summary["conditioning"] == "10:20 Hz"].set_index("design")
    expected = {"naive": (0.48, 0.0), "keeps_all": (0.9, 0.1), "small": (0.225, 0.75),
                "balanced": (0.512, 0.6), "dominated": (0.448, 0.4), "late": (0.081, 0.7),
                "wrong_sign": (0.03, 0.5), "nothing": (0.0, 1.0)}
    for design, (feel, removed) in expected.items():
        assert mine.loc[design, "feel_kept"] == pytest.approx(feel)
        assert mine.loc[design, "load_removed"] == pytest.approx(removed)
    assert mine.loc["balanced", "failed"] == 1 and mine.loc["balanced", "cases"] == 3
    # late, wrong_sign and nothing keep no feel: not on any front, not ranked, listed last
    for bad in ("late", "wrong_sign", "nothing"):
        assert not mine.loc[bad, "keeps_feel"] and mine.loc[bad, "standing"] == "keeps no feel"
    assert pd.isna(mine.loc["late", "pareto_front"]) and pd.isna(mine.loc["nothing", "rank"])
    fronts = mine["pareto_front"].dropna().to_dict()
    assert {d for d, f in fronts.items() if f == 1} == {"keeps_all", "small", "balanced"}
    assert fronts["dominated"] == 2 and fronts["naive"] == 2  # both below balanced
    # within a front by feel + load: balanced 1.112 > keeps_all 1.0 > small 0.975, then
    # dominated 0.848 > naive 0.48; the unranked after them
    order = mine.sort_values("rank", na_position="last").index.tolist()
    assert order[:5] == ["balanced", "keeps_all", "small", "dominated", "naive"]
    assert list(mine.index)[-3:] == ["nothing", "late", "wrong_sign"]
    assert mine.loc["late", "soil_lag"] == pytest.approx(0.45)  # the lag is shown
    assert FEEL_FLOOR > 0.081


def test_pareto_ranks_by_hand():
    points = np.array([[1, 0], [0, 1], [0.5, 0.5], [0.4, 0.4], [0.1, 0.1], [0.4, 0.4]])
    assert pareto_ranks(points).tolist() == [1, 1, 1, 2, 3, 2]


def test_variations_change_what_they_name():
    base = load_scenario(SCENARIO)
    varied = varied_scenario(SCENARIO, (("soil.cutting", 2.5e5), ("seed", 7), ("noise.imu", 0.0)))
    assert varied.soil.cutting == 2.5e5 and varied.seed == 7 and varied.noise.imu == 0.0
    assert varied.soil.stiffness == base.soil.stiffness
    site = varied_scenario(SCENARIO, (("base.c_b", 2.0e5),))
    assert site.ground.c_b == 2.0e5 and site.ground.k_b == base.ground.k_b
    with pytest.raises(SweepError, match=r"variation 'soil\.colour': unknown"):
        varied_scenario(SCENARIO, (("soil.colour", 1.0),))
    assert len(grid({"seed": [1, 2, 3], "soil.cutting": [1e5, 2e5]})) == 6


@pytest.mark.parametrize("seed", ["-1", "1.5", "2147483647"])
def test_a_seed_is_checked_as_a_scenario_file_checks_it(tmp_path, capsys, seed):
    text = scenario_path(SCENARIO).read_text()
    path = tmp_path / "seeded.toml"
    path.write_text(f"seed = {seed}\n" + "\n".join(line for line in text.splitlines()
                                                if not line.startswith("seed")))
    with pytest.raises(ScenarioError) as from_file:
        load_scenario(path)
    checker = str(from_file.value).split(": ", 1)[1]  # the message after the file name
    assert main(["bench", SCENARIO, "--grid", f"seed={seed}", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert f"seed={seed}" in err and checker in err
    assert not (tmp_path / "b").exists()  # refused before anything ran


def test_bad_ranges_and_conditionings_name_the_option(tmp_path, capsys):
    out = str(tmp_path / "b")
    assert main(["bench", SCENARIO, "--sample", "2", "--range", "seed=3:1", "--out", out]) == 2
    assert "--range seed=3:1: expected LO < HI" in capsys.readouterr().err
    assert main(["bench", SCENARIO, "--sample", "2", "--range", "a=1:3", "--out", out]) == 2
    assert "variation 'a': unknown" in capsys.readouterr().err
    assert main(["bench", SCENARIO, "--conditioning", "5:2", "--out", out]) == 2
    assert ("--conditioning 5:2: conditioning: 'cond_pass_hz' = 5 must be below 'cond_stop_hz'"
            " = 2") in capsys.readouterr().err
    assert main(["bench", SCENARIO, "--conditioning", "10", "--out", out]) == 2
    assert "--conditioning 10: expected PASS:STOP" in capsys.readouterr().err
    assert main(["bench", SCENARIO, "--grid", "soil.density=-5", "--out", out]) == 2
    assert "soil: field 'density': expected a positive number" in capsys.readouterr().err
    assert main(["bench", SCENARIO, "--design", "selective_coupeld", "--out", out]) == 2
    assert ("no design named 'selective_coupeld' (did you mean 'selective_coupled'?"
            in capsys.readouterr().err)


# --- deliberately bad designs on a record whose soil-caused seat motion is known ----------

@pytest.fixture()
def synthetic_bench(soil_benchmark):
    return soil_benchmark


def test_bad_designs_rank_badly(synthetic_bench):
    _, table, summary = synthetic_bench
    assert (table["status"] == "ok").all(), table["error"].tolist()
    mine = summary[summary["conditioning"] == "10:20 Hz"].set_index("design")
    assert mine.loc["selective_ext", "rank"] == 1
    ranked = mine.dropna(subset=["rank"])
    for bad in ("nothing", "late"):
        assert mine.loc[bad, "standing"] == "keeps no feel"
    # the wrong sign keeps the selection's load but not its feel: below the right sign and
    # below the full reproduction
    if "wrong_sign" in ranked.index:
        assert ranked.loc["wrong_sign", "rank"] > ranked.loc["naive", "rank"]
    assert mine.loc["wrong_sign", "feel_kept"] < 0.2 * mine.loc["selective_ext", "feel_kept"]
    # what "late" looks like: its best correlation sits at the end of the lag window
    assert mine.loc["late", "soil_lag"] > 0.4
    assert mine.loc["selective_ext", "soil_lag"] < 0.1
    # the paper's conditioning is ranked on its own and keeps less feel for everyone
    paper = summary[summary["conditioning"] == "1:3 Hz"].set_index("design")
    assert paper.loc["naive", "feel_kept"] < mine.loc["naive", "feel_kept"]


def test_every_design_ran_at_the_benchmark_conditioning(synthetic_bench):
    _, table, _ = synthetic_bench
    for (pass_hz, stop_hz), rows in table.groupby(["cond_pass_hz", "cond_stop_hz"]):
        design = lowpass_design(pass_hz, stop_hz)
        b, a = signal.sos2tf(design.sos)
        _, delay = signal.group_delay((b, a), w=[1e-6])
        expected = (delay[0] + 8) * DT  # the low-pass's DC group delay + 2 × 4 stencil samples
        np.testing.assert_allclose(rows["seat_latency_s"], expected, rtol=1e-6)
    # naive's own table asks for 20/40 Hz; the benchmark's 10/20 Hz replaced it
    assert set(table[table["design"] == "naive"]["conditioning"]) == {"10:20 Hz", "1:3 Hz"}


def test_case_scores_recomputed_from_the_traces(synthetic_bench):
    out, table, _ = synthetic_bench
    for row in table[table["conditioning"] == "10:20 Hz"].itertuples():
        traces = read_traces(out, row.key)
        t, a = traces["t"].to_numpy(), traces["seat_alpha"].to_numpy()
        x = traces["true_ddq1_soil"].to_numpy()
        band_sum = band_amplitude_sum(a, 1.0 / DT)
        values = table.set_index("key").loc[row.key]
        assert values["resonance.band_sum.seat_alpha"] == pytest.approx(band_sum, rel=1e-9,
                                                                          abs=1e-15)
        if not np.any(a):
            assert np.isnan(values[SOIL_CORRELATION])
            continue
        best = brute_feel(a, x, t)
        assert values[SOIL_CORRELATION] == pytest.approx(best.correlation, rel=1e-9)
        assert values[SOIL_LAG] == pytest.approx(best.lag)
        assert values[SOIL_GAIN] == pytest.approx(best.gain, rel=1e-7)
        assert values[SOIL_ANTIPHASE] == pytest.approx(best.antiphase, rel=1e-9, abs=1e-12)
    summary = design_summary(table)
    ext = summary[(summary["design"] == "selective_ext")
                  & (summary["conditioning"] == "10:20 Hz")].iloc[0]
    assert ext["feel_kept"] == pytest.approx(
        feel_kept(ext["soil_correlation"], ext["soil_lag"], ext["soil_gain"],
                  ext["soil_antiphase"]), rel=1e-12)
    rows = table[table["conditioning"] == "10:20 Hz"].set_index("design")
    rel = rows.loc["selective_ext", LOAD_SCORES[1]] / rows.loc["naive", LOAD_SCORES[1]]
    assert ext[f"rel.{LOAD_SCORES[1]}"] == pytest.approx(rel, rel=1e-12)


# --- deliberately bad designs on the plant -----------------------------------------------------

#: The references and deliberately bad designs, each wrong in one way: nothing, the wrong sign
#: (of the coupled design and of the study's), late (the coupled design through 0.5 Hz).
PLANT_DESIGNS = """
[designs.naive]
source_mode = 1
[designs.selective_ext]
source_mode = 0
w_ext = 1.0
[designs.selective_coupled]
source_mode = 0
w_ext = 1.0
coupled = 1
F_lag = 0.01
[designs.nothing]
source_mode = 0
w_ext = 0.0
[designs.wrong_sign]
source_mode = 0
w_ext = -1.0
coupled = 1
F_lag = 0.01
[designs.wrong_sign_ext]
source_mode = 0
w_ext = -1.0
[designs.late]
source_mode = 0
w_ext = 1.0
coupled = 1
F_lag = 0.01
post_lowpass_hz = 0.5
"""


def test_bad_designs_rank_badly_on_the_plant(tmp_path):
    """On the plant's bucket impact every deliberately bad design keeps no feel, even the
    study's design negated, whose best correlation (half a rocking period later) beats the
    right sign's; the designs that carry the soil's effect are ranked."""
    designs = tmp_path / "designs.toml"
    designs.write_text(PLANT_DESIGNS)
    names = ["naive", "selective_ext", "selective_coupled", "nothing", "wrong_sign",
             "wrong_sign_ext", "late"]
    table = run_sweep([Case(SCENARIO, d) for d in names], tmp_path / "bench", designs,
                      workers=2)
    assert (table["status"] == "ok").all(), table["error"].tolist()
    summary = design_summary(table).set_index("design")
    for bad in ("nothing", "wrong_sign", "wrong_sign_ext", "late"):
        assert summary.loc[bad, "standing"] == "keeps no feel", bad
        assert summary.loc[bad, "feel_kept"] < FEEL_FLOOR
    assert set(summary.dropna(subset=["rank"]).index) == {"naive", "selective_ext",
                                                         "selective_coupled"}
    negated, right = summary.loc["wrong_sign_ext"], summary.loc["selective_ext"]
    assert negated["soil_correlation"] > right["soil_correlation"]
    assert negated["soil_antiphase"] == pytest.approx(right["soil_correlation"], rel=1e-6)
    assert negated["feel_kept"] < 0.2 * right["feel_kept"]
    assert summary.loc["late", "soil_lag"] > 0.3


# --- real scenarios: failures, resume, Dask, the command --------------------------------------

def counting_worker(case, designs_file, fmus):
    """The real case runner, leaving a mark per call (to count runs across processes)."""
    marks = os.environ["BENCH_MARKS"]
    with open(os.path.join(marks, f"{case.key}-{os.getpid()}-{os.urandom(4).hex()}"), "w"):
        pass
    if case.design == "crashes":
        os._exit(3)  # the worker process dies, as a segfaulting FMU would take it down
    return safe_case_row(case, designs_file, fmus)


@pytest.fixture()
def marks(tmp_path, monkeypatch):
    folder = tmp_path / "marks"
    folder.mkdir()
    monkeypatch.setenv("BENCH_MARKS", str(folder))
    return folder


def test_sweep_table_failures_and_resume(tmp_path, marks):
    designs = tmp_path / "designs.toml"
    designs.write_text(
        '[designs.naive]\nsource_mode = 1\ncond_pass_hz = 20.0\ncond_stop_hz = 40.0\n'
        '[designs.selective_ext]\nw_ext = 1.0\n[designs.crashes]\nw_ext = 1.0\n')
    out = tmp_path / "bench"
    cases = [Case(SCENARIO, d) for d in ("naive", "selective_ext", "crashes")]
    cases.append(Case("no_such_scenario", "naive"))
    table = run_sweep(cases, out, designs, workers=2, worker=counting_worker)
    assert len(table) == len(cases) and set(table["key"]) == {c.key for c in cases}
    by_key = table.set_index("key")
    assert by_key.loc[cases[0].key, "status"] == "ok"
    assert by_key.loc[cases[1].key, "status"] == "ok"
    assert by_key.loc[cases[2].key, "status"] == "crashed"
    assert by_key.loc[cases[3].key, "status"] == "failed"
    assert "no_such_scenario" in by_key.loc[cases[3].key, "error"]
    assert table["status"].notna().all()
    # the ok case's scores are the scores of running it alone
    alone = safe_case_row(cases[1], designs)
    assert by_key.loc[cases[1].key, LOAD_SCORES[1]] == pytest.approx(alone[LOAD_SCORES[1]],
                                                                     rel=1e-12)
    assert read_traces(out, cases[1].key) is not None
    # interrupted: one finished case lost; the re-run computes only what is not finished
    (out / "cases" / f"{cases[0].key}.json").unlink()
    before = {p.name.split("-")[0] for p in marks.iterdir()}
    for p in marks.iterdir():
        p.unlink()
    again = run_sweep(cases, out, designs, workers=2, worker=counting_worker)
    rerun = {p.name.split("-")[0] for p in marks.iterdir()}
    assert cases[1].key not in rerun and cases[0].key in rerun
    assert rerun <= before
    pd.testing.assert_series_equal(
        again.set_index("key").loc[cases[1].key, list(LOAD_SCORES)],
        by_key.loc[cases[1].key, list(LOAD_SCORES)])
    summary = write_bench_outputs(again, out)
    assert (out / "pareto_10_20_Hz.png").stat().st_size > 10_000
    assert set(summary["design"]) == {"naive", "selective_ext", "crashes"}


def _ran(marks) -> set[str]:
    """The case keys run since the last call (their marks then removed)."""
    keys = {p.name.split("-")[0] for p in marks.iterdir()}
    for p in marks.iterdir():
        p.unlink()
    return keys


def test_a_rerun_recomputes_exactly_the_cases_whose_inputs_changed(tmp_path, marks):
    """A finished case is reused only when its design's table, its scenario (and machine)
    and the code are what it ran from: an edited design or scenario runs again."""
    scenario = tmp_path / "impact.toml"
    text = scenario_path(SCENARIO).read_text()
    assert "\nduration = 10.0\n" in text and "\nseed = " in text
    scenario.write_text(text.replace("\nduration = 10.0\n", "\nduration = 7.0\n"))
    designs = tmp_path / "designs.toml"
    naive = '[designs.naive]\nsource_mode = 1\ncond_pass_hz = 20.0\ncond_stop_hz = 40.0\n'
    designs.write_text(naive + '[designs.selective_ext]\nw_ext = 1.0\n')
    cases = [Case(str(scenario), d) for d in ("naive", "selective_ext")]
    out = tmp_path / "bench"
    first = run_sweep(cases, out, designs, workers=1, worker=counting_worker).set_index("design")
    assert _ran(marks) == {c.key for c in cases}
    run_sweep(cases, out, designs, workers=1, worker=counting_worker)
    assert _ran(marks) == set()
    designs.write_text(naive + '[designs.selective_ext]\nw_ext = 1.0\nseat_scale = 0.5\n')
    scaled = run_sweep(cases, out, designs, workers=1, worker=counting_worker).set_index("design")
    assert _ran(marks) == {cases[1].key}
    we_rms = LOAD_SCORES[1]
    assert scaled.loc["selective_ext", we_rms] == pytest.approx(
        0.5 * first.loc["selective_ext", we_rms], rel=1e-9)
    assert scaled.loc["naive", we_rms] == first.loc["naive", we_rms]
    scenario.write_text(scenario.read_text().replace("\nseed = ", "\nseed = 1", 1))
    run_sweep(cases, out, designs, workers=1, worker=counting_worker)
    assert _ran(marks) == {c.key for c in cases}


def test_dask_gives_the_process_pool_table(tmp_path):
    distributed = pytest.importorskip("distributed")
    cases = [Case(SCENARIO, d) for d in ("naive", "selective_ext")]
    local = run_sweep(cases, tmp_path / "local", workers=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        dask = run_sweep(cases, tmp_path / "dask", executor="dask",
                         scheduler=cluster.scheduler_address)
    score_columns = [c for c in local.columns if c.startswith(("iso", "lumbar", "resonance",
                                                               "similarity", "feel"))]
    pd.testing.assert_frame_equal(local[["key", *score_columns]], dask[["key", *score_columns]])


def test_bench_command_writes_the_report(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", SCENARIO, "--design", "selective_ext", "--out", str(out),
                 "--workers", "1"]) == 0
    summary = pd.read_csv(out / "summary.csv")
    assert set(summary["design"]) == {"naive", "selective_ext"}
    assert set(summary["conditioning"]) == {"10:20 Hz"}
    table = pd.read_csv(out / "bench.csv")
    assert len(table) == 2 and (table["status"] == "ok").all()
    assert "ranking at conditioning 10:20 Hz" in capsys.readouterr().out
    for name in ("bench.md", "bench.html", "pareto_10_20_Hz.png"):
        assert (out / name).stat().st_size > 500
    assert len(list((out / "figures").glob("case_*_commands.png"))) == 1


def test_bench_command_rejects_bad_grids(tmp_path, capsys):
    assert main(["bench", SCENARIO, "--grid", "soil.colour=1,2", "--out",
                 str(tmp_path / "b")]) == 2
    assert "variation 'soil.colour': unknown" in capsys.readouterr().err


def test_every_design_is_checked_on_every_scenario_s_machine(tmp_path, capsys):
    # a design that cannot run on the second scenario's 3-link machine would fail its case
    # there and be ranked over one case against naive's two
    scenario = write_scenario(tmp_path, 3)
    designs = tmp_path / "designs.toml"
    designs.write_text('[designs.naive]\nsource_mode = 1\n\n'
                       '[designs.four_links]\nw_ext = 1.0\n"w_acc[4]" = 0.5\n')
    out = tmp_path / "b"
    assert main(["bench", SCENARIO, str(scenario), "--designs", str(designs),
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert (f"{designs}: design 'four_links': unknown parameter 'w_acc[4]': this machine has"
            f" w_acc[1] … w_acc[3] (scenario {scenario} runs on {tmp_path / 'machine3.toml'},"
            " 3 links)") in err, err
    assert not out.exists()


def test_an_unreachable_dask_scheduler_is_one_line_naming_the_option(tmp_path, capsys):
    dask = pytest.importorskip("dask")
    out = tmp_path / "b"
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        assert main(["bench", SCENARIO, "--design", "selective_ext", "--executor", "dask",
                     "--scheduler", "tcp://127.0.0.1:1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("salient-seat bench: error: --scheduler tcp://127.0.0.1:1: cannot"
                          " reach a Dask scheduler at that address (") and err.count("\n") == 1
    assert not (out / "bench.csv").exists()


def test_a_repeated_grid_key_is_refused_not_dropped(tmp_path, capsys):
    out = tmp_path / "b"
    assert main(["bench", SCENARIO, "--design", "selective_ext", "--grid", "seed=1,2",
                 "--grid", "seed=3", "--out", str(out)]) == 2
    assert ("--grid seed=3: 'seed' is already varied by an earlier --grid; give all its values"
            " in one, --grid seed=V1,V2,...") in capsys.readouterr().err
    assert not out.exists()


def test_the_grid_help_names_every_variation_key(capsys):
    # --help cannot load the scenario checker, so the help's families are written beside it
    def covers(family: str, key: str) -> bool:
        group, _, field = family.partition(".")
        return family == key or (field == "FIELD" and key.startswith(f"{group}."))

    keys = variation_keys()
    assert all(any(covers(f, k) for f in VARIATION_FAMILIES) for k in keys)
    assert all(any(covers(f, k) for k in keys) for f in VARIATION_FAMILIES)
    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    assert " ".join(capsys.readouterr().out.split()).count(
        "over values: seed, soil.FIELD, noise.FIELD, base.k_b, base.c_b") == 1


def test_a_scenario_given_several_ways_is_one_scenario_of_the_sweep(tmp_path, monkeypatch):
    """By name, by a path relative to the folder the command runs in, by its absolute path:
    one scenario, one key per case (so a re-run given it another way reuses the cases and a
    report does not rank it twice); a user's own file is named by its absolute path."""
    shipped = scenario_path(SCENARIO).resolve()
    mine = tmp_path / "mine.toml"
    mine.write_text(shipped.read_text())
    monkeypatch.chdir(shipped.parent.parent)
    args = parser().parse_args(["bench", SCENARIO, f"scenarios/{shipped.name}", str(shipped),
                                "--design", "selective_ext"])
    assert {c.scenario for c in cases_of(args)} == {SCENARIO}
    monkeypatch.chdir(tmp_path)
    args = parser().parse_args(["bench", "mine.toml", str(mine), "--design", "selective_ext"])
    cases = cases_of(args)
    assert {c.scenario for c in cases} == {str(mine.resolve())} and len(cases) == 2


def test_a_run_in_which_the_soil_never_moved_the_seat_has_no_feel_to_score(tmp_path):
    """A soil truth of 0 throughout (a bucket that never meets the soil) is no truth to score
    the feel against: the case's feel is "feel not scored", as for a run without the column,
    not "keeps no feel" for every design, naive included."""
    run = read_run(write_run(tmp_path / "run"))
    assert has_soil_truth(run)
    still = run.signals.assign(true_ddq1_soil=0.0)
    assert not has_soil_truth(dataclasses.replace(run, signals=still))
    assert not has_soil_truth(dataclasses.replace(run, signals=still.drop(
        columns="true_ddq1_soil")))
    table = hand_table()
    table.loc[table["scenario"] == "a", "soil_truth"] = 0.0
    table = table[table["scenario"] == "a"]
    summary = design_summary(table)
    assert set(summary["standing"]) == {"feel not scored"}


def test_a_design_s_own_conditioning_that_the_bench_replaces_is_not_held_against_it(tmp_path):
    """A design that sets only ``cond_pass_hz = 5`` (above the unit's default stop edge, 3 Hz)
    cannot run as it is, but a benchmark replaces both edges with its ``--conditioning``: there
    it is checked, and run, on 10:20 Hz (it used to be refused before the bench began)."""
    designs = tmp_path / "designs.toml"
    designs.write_text("[designs.naive]\nw_ext = 0.0\n[designs.mine]\ncond_pass_hz = 5.0\n")
    scenario = load_scenario(SCENARIO)
    check_designs({SCENARIO: scenario}, designs, ["naive", "mine"], [(10.0, 20.0)])
    settings = case_settings(Case(SCENARIO, "mine", conditioning=(10.0, 20.0)), scenario,
                             designs)
    assert (settings["cond_pass_hz"], settings["cond_stop_hz"]) == (10.0, 20.0)
    with pytest.raises(DesignError, match=r"'cond_pass_hz' = 5 must be below 'cond_stop_hz' = 3"):
        select_design(unit_model("SalientSeat", scenario.machine), "mine", designs)
