"""The coupled designs on machines that are not in the repository, judged against what the
soil really did to each machine's seat (the plant's counterfactual twin, ``true_ddq1_soil``).

The machines are the shipped one scaled by dimensional analysis to a 6 t and a 20 t class
(``tests/helpers/machines.py``: lengths 0.8× and 1.18×, masses 0.45× and 1.55×, inertias,
stiffness and damping by M·L², relief torques by M·L), the 6 t one on a ground 20 % softer
and the 20 t one on a ground 10 % stiffer than its size alone gives. Each scenario is a
shipped one with its ``machine`` pointing at the new file; the benchmark's own case runner
runs it at 10:20 Hz conditioning. The scores are recomputed here from the traces with
``numpy.corrcoef`` over the lag window (``tests/helpers/feel_reference.py``), not with the
harness's feel function.

What is claimed, with the measured figures (models/README.md §4.5):

- ``selective_coupled_soft`` keeps r >= 0.9 on paper_cycle on both machines (measured 0.953
  and 0.959);
- its load is the load of the motion it is asked to reproduce, no more: the We-weighted
  r.m.s. of its command is within 5 % of the soil-caused motion's own on paper_cycle
  (measured −0.5 % to +0.3 %; on every digging scenario and machine −13 % to +3 %), where the
  study's design sits lower only by missing that motion (its gain against the truth 0.26–0.32
  on paper_cycle);
- on fine_grading on the 6 t machine the shortfall is the force sensor, not the model: with
  the scenario's 250 N force noise the coupled path keeps r = 0.57, with a noise-free force
  estimate 0.994, and no filter after it reaches 0.9 (the best linear one, fitted to the
  truth on other noise seeds, 0.829–0.874);
- ``selective_coupled_split``, which low-passes each force component on its own before the
  model, gets past that bound on every one of the six seeds (0.892–0.920, mean 0.906), to
  within 0.02 of two filters fitted to the truth on the components' commands (0.898–0.926),
  and keeps the adaptive design's feel in the same machine's clay_hard_dig;
- ``selective_coupled_scaled`` (0.35 of the adaptive design's size) loads less than the study's
  design even where the soil moves the machine most against what that design sees
  (sand_fast_cycle on the 20 t machine, where its scale was chosen), and on paper_cycle;
- what fine grading asks of the force estimate, on every machine: with its noise at 8 % of the
  grading force (r.m.s. over the contact) the soft design keeps r >= 0.9 (measured 0.913–0.950
  over three machines and three noise seeds), at 20 % it does not (0.69–0.80);
- ``selective_coupled_ground`` finds each machine's ground when it stands on twice its file's,
  also the 20 t machine in bucket_impact, whose tracks' edge lifts before the first impact.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.designs import DEFAULT_DESIGNS, select_design
from harness.scenario import Scenario, load_scenario, scenario_path
from harness.scores.feel import SETTLE_S
from harness.scores.iso2631 import rms, weighted
from harness.signals import seat_input_columns
from harness.simulation.direct import run_plant, run_seat
from harness.studies.bench import LOAD_SCORES, TRACES, Case, safe_case_row, varied_scenario
from models.fmu.registry import unit_model
from tests.helpers.feel_reference import band_amplitude_sum, brute_feel
from tests.helpers.machines import scaled_machine_text, write_site_scenario

CONDITIONING = (10.0, 20.0)
MACHINES = {"mini6": (0.8, 0.45, 0.8), "big20": (1.18, 1.55, 1.1)}


def _scenario(folder: Path, scenario: str, machine: str) -> str:
    length, mass, ground = MACHINES[machine]
    (folder / f"{machine}.toml").write_text(
        scaled_machine_text(length, mass, ground, name=f"{machine} (scaled, test)"))
    text = scenario_path(scenario).read_text()
    assert 'machine = "sk135sr5"' in text
    path = folder / f"{scenario}_{machine}.toml"
    path.write_text(text.replace('machine = "sk135sr5"', f'machine = "{machine}.toml"'))
    return str(path)


def _traces(scenario: str, design: str, variation=()) -> dict[str, np.ndarray]:
    row = safe_case_row(Case(scenario, design, variation, "direct", CONDITIONING),
                        DEFAULT_DESIGNS)
    assert row["status"] == "ok", row.get("error")
    return {c: row[TRACES][c].to_numpy() for c in row[TRACES].columns}


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("outside_machines")


@pytest.mark.parametrize("machine", sorted(MACHINES))
def test_soft_coupled_design_keeps_the_feel_at_the_load_of_the_soils_motion(folder, machine):
    traces = _traces(_scenario(folder, "paper_cycle", machine), "selective_coupled_soft")
    command, truth, t = traces["seat_alpha"], traces["true_ddq1_soil"], traces["t"]
    assert brute_feel(command, truth, t).correlation >= 0.9
    fs = 1.0 / (t[1] - t[0])
    ratio = rms(weighted(command, fs)) / rms(weighted(truth, fs))
    assert ratio == pytest.approx(1.0, abs=0.05)


def test_fine_grading_on_the_small_machine_is_limited_by_the_force_sensor(folder):
    scenario = _scenario(folder, "fine_grading", "mini6")
    noisy = _traces(scenario, "selective_coupled")
    clean = _traces(scenario, "selective_coupled", (("noise.force", 0.0),))
    np.testing.assert_array_equal(noisy["true_ddq1_soil"], clean["true_ddq1_soil"])
    r_noisy = brute_feel(noisy["seat_alpha"], noisy["true_ddq1_soil"], noisy["t"]).correlation
    r_clean = brute_feel(clean["seat_alpha"], clean["true_ddq1_soil"], clean["t"]).correlation
    assert r_clean >= 0.98
    assert r_noisy <= 0.7


#: Look-ahead and memory (s) of the filters fitted to the truth below: the look-ahead is a
#: delay the feel's lag window admits (the soft design's own lag is 0.16 s).
BOUND_AHEAD, BOUND_MEMORY = 0.3, 0.5


def _lagged_copies(signal: np.ndarray, ahead: int, memory: int) -> np.ndarray:
    """Columns ``signal[n + ahead − j]`` for ``j = 0 … ahead + memory`` (a filter's taps)."""
    return np.column_stack([np.roll(signal, j - ahead) for j in range(ahead + memory + 1)])


NOISE_SEEDS = range(1, 7)


def _fold_bounds(channels: list[list[np.ndarray]], truths: list[np.ndarray],
                 t: np.ndarray) -> list[float]:
    """The best linear filters (0.3 s ahead, 0.5 s back: any delay the lag window admits) of
    each run's ``channels``, fitted together by least squares to the truth itself on all runs
    but one and judged on that one: their correlation in each fold."""
    fs = 1.0 / (t[1] - t[0])
    ahead, memory = round(BOUND_AHEAD * fs), round(BOUND_MEMORY * fs)
    inside = (t > SETTLE_S + BOUND_MEMORY) & (t < t[-1] - BOUND_AHEAD)
    taps = [np.hstack([_lagged_copies(c, ahead, memory)[inside] for c in run])
            for run in channels]
    kept = [truth[inside] for truth in truths]
    bounds = []
    for held_out in range(len(taps)):
        fitted = [i for i in range(len(taps)) if i != held_out]
        weights, *_ = np.linalg.lstsq(np.vstack([taps[i] for i in fitted]),
                                      np.concatenate([kept[i] for i in fitted]), rcond=None)
        bounds.append(np.corrcoef(taps[held_out] @ weights, kept[held_out])[0, 1])
    return bounds


@pytest.fixture(scope="module")
def fine_grading_folds(folder) -> dict[str, list[float]]:
    """On the 6 t machine's fine grading, six noise seeds: the fold bounds (``_fold_bounds``)
    of ``selective_coupled``'s command (``whole``) and of its two commands driven by one
    measured force component each, the other set to zero (``components``)."""
    scenario = _scenario(folder, "fine_grading", "mini6")
    settings = select_design(unit_model("SalientSeat", load_scenario(scenario).machine),
                             "selective_coupled").parameters | {
        "cond_pass_hz": CONDITIONING[0], "cond_stop_hz": CONDITIONING[1]}
    whole, components, truths = [], [], []
    for seed in NOISE_SEEDS:
        site = varied_scenario(scenario, (("seed", seed),))
        signals = run_plant(site).signals
        columns = seat_input_columns(site.machine.n)
        u = signals[columns].to_numpy(dtype=float)
        whole.append([run_seat(site.machine, u, settings)["seat_alpha"].to_numpy()])
        alone = []
        for zeroed in ("F_y", "F_x"):
            v = u.copy()
            v[:, columns.index(zeroed)] = 0.0
            alone.append(run_seat(site.machine, v, settings)["seat_alpha"].to_numpy())
        components.append(alone)
        truths.append(signals["true_ddq1_soil"].to_numpy())
    t = signals["t"].to_numpy()
    return {"whole": _fold_bounds(whole, truths, t),
            "components": _fold_bounds(components, truths, t)}


def test_no_filter_of_the_force_path_reaches_the_target_in_the_small_machines_fine_grading(
        folder, fine_grading_folds):
    """Whatever filter follows the coupled path, its feel on the 6 t machine's fine grading is
    bounded by the force estimate's noise: the best linear filter of ``selective_coupled``'s
    command, fitted to the truth itself on five noise seeds and judged on the sixth, stays
    below 0.9 in every one of the six folds (measured 0.829–0.874), while it beats the soft
    design's 4 Hz low-pass (measured 0.796 on the scenario's own seed). Two filters, one of
    the command each force component drives alone, get further in every fold (measured
    0.898–0.926): before the model the components' signal and noise differ."""
    scenario = _scenario(folder, "fine_grading", "mini6")
    soft = _traces(scenario, "selective_coupled_soft")
    soft_r = brute_feel(soft["seat_alpha"], soft["true_ddq1_soil"], soft["t"]).correlation
    whole, components = fine_grading_folds["whole"], fine_grading_folds["components"]
    assert max(whole) < 0.9
    assert min(whole) > soft_r
    assert all(c > w + 0.02 for c, w in zip(components, whole, strict=True))


def test_each_force_component_on_its_own_gets_past_that_bound(folder, fine_grading_folds):
    """Before the model, each component of the force has its own share of signal and noise:
    ``selective_coupled_split`` low-passes each where it is noise, and on each of the same six
    noise seeds keeps more of the soil than the best filter fitted to the truth after the
    coupled path in any fold (measured 0.892–0.920, mean 0.906; the adaptive design, one
    low-pass after the model, 0.828 on the four first) and comes within 0.02 of the two
    filters fitted to the truth on the components (at most 0.017 behind them), while
    clay_hard_dig on the same machine, whose components both carry the soil's fast content,
    keeps the adaptive design's feel (measured 0.980 against 0.981)."""
    scenario = _scenario(folder, "fine_grading", "mini6")
    split = [_traces(scenario, "selective_coupled_split", (("seed", seed),))
             for seed in NOISE_SEEDS]
    feel = [brute_feel(r["seat_alpha"], r["true_ddq1_soil"], r["t"]).correlation for r in split]
    assert min(feel) > max(fine_grading_folds["whole"])
    assert np.mean(feel) >= 0.9
    assert all(f >= c - 0.02
               for f, c in zip(feel, fine_grading_folds["components"], strict=True))
    clay = _scenario(folder, "clay_hard_dig", "mini6")
    by_design = {design: _traces(clay, design)
                 for design in ("selective_coupled_split", "selective_coupled_adaptive")}
    clay_feel = {d: brute_feel(r["seat_alpha"], r["true_ddq1_soil"], r["t"]).correlation
                 for d, r in by_design.items()}
    assert clay_feel["selective_coupled_split"] >= clay_feel["selective_coupled_adaptive"] - 0.01


def test_scaled_coupled_design_keeps_more_feel_than_the_studys_with_less_load():
    """paper_cycle: ``selective_coupled_scaled`` (0.35 of the adaptive design) correlates
    better with the soil's motion than the study's design, carries more of its size, and its
    command is smaller both ISO-weighted and in the 4–5 Hz band (measured: r 0.977 against
    0.413, gain 0.34 against 0.29, We r.m.s. 0.64 and 4–5 Hz amplitude 0.64 of the study's
    design's; the benchmark's mean load 0.31 against 0.52)."""
    scenario = str(scenario_path("paper_cycle"))
    scaled = _traces(scenario, "selective_coupled_scaled")
    study = _traces(scenario, "selective_ext")
    t, truth = scaled["t"], scaled["true_ddq1_soil"]
    fs = 1.0 / (t[1] - t[0])
    feel_scaled = brute_feel(scaled["seat_alpha"], truth, t)
    feel_study = brute_feel(study["seat_alpha"], truth, t)
    assert feel_scaled.correlation >= 0.9 and feel_study.correlation <= 0.6
    assert feel_scaled.gain > feel_study.gain
    weighted_ratio = (rms(weighted(scaled["seat_alpha"], fs))
                      / rms(weighted(study["seat_alpha"], fs)))
    band_ratio = (band_amplitude_sum(scaled["seat_alpha"], fs)
                  / band_amplitude_sum(study["seat_alpha"], fs))
    assert weighted_ratio < 1.0
    assert band_ratio < 0.8


def test_scaled_design_loads_less_than_the_studys_where_the_soil_moves_most(folder):
    """sand_fast_cycle on the 20 t machine, where the soil's own motion carries 1.9 times
    naive's load and the study's design has the least of it (gain 0.17): the scale of
    ``selective_coupled_scaled`` was chosen here (it binds at 0.36), and its command is still
    the smaller one by the mean of the benchmark's five load scores and by an ISO-weighted
    r.m.s. recomputed from the traces (measured: mean load relative to naive 0.81 against
    0.83, We r.m.s. 0.81 of the study's design's; its 4–5 Hz content alone is 2.7 times the
    study's, whose 2.5 Hz mode leaves that band nearly empty here), with twice the study's
    correlation (0.980 against 0.453) and more of the soil's motion's size (0.31 against
    0.17)."""
    scenario = _scenario(folder, "sand_fast_cycle", "big20")
    rows = {design: safe_case_row(Case(scenario, design, (), "direct", CONDITIONING),
                                  DEFAULT_DESIGNS)
            for design in ("naive", "selective_ext", "selective_coupled_scaled")}
    assert all(row["status"] == "ok" for row in rows.values())

    def load(design: str) -> float:
        return float(np.mean([rows[design][k] / rows["naive"][k] for k in LOAD_SCORES]))

    assert load("selective_coupled_scaled") < load("selective_ext")
    traces = {d: {c: r[TRACES][c].to_numpy() for c in r[TRACES].columns}
              for d, r in rows.items()}
    scaled, study = traces["selective_coupled_scaled"], traces["selective_ext"]
    t, truth = scaled["t"], scaled["true_ddq1_soil"]
    fs = 1.0 / (t[1] - t[0])
    assert rms(weighted(scaled["seat_alpha"], fs)) < rms(weighted(study["seat_alpha"], fs))
    feel_scaled = brute_feel(scaled["seat_alpha"], truth, t)
    feel_study = brute_feel(study["seat_alpha"], truth, t)
    assert feel_scaled.correlation >= max(0.9, 2.0 * feel_study.correlation)
    assert feel_scaled.gain > feel_study.gain


@pytest.mark.parametrize("machine", ["sk135sr5", *sorted(MACHINES)])
def test_fine_grading_keeps_the_feel_while_the_force_noise_is_small_against_the_grade(
        folder, machine):
    """The soft design's feel in fine grading is set by the force estimate's noise against the
    grading force, whatever the machine's size: r >= 0.9 with the noise (per axis) at 8 % of
    the soil force's r.m.s. over the contact, not at 20 %."""
    scenario = (str(scenario_path("fine_grading")) if machine == "sk135sr5"
                else _scenario(folder, "fine_grading", machine))
    plant = run_plant(varied_scenario(scenario, ())).signals
    soil = np.hypot(plant["true_F_soil_x"], plant["true_F_soil_y"]).to_numpy()
    grade = np.sqrt(np.mean(soil[soil > 0] ** 2))

    def correlation(noise_share: float) -> float:
        traces = _traces(scenario, "selective_coupled_soft",
                         (("noise.force", noise_share * grade),))
        return brute_feel(traces["seat_alpha"], traces["true_ddq1_soil"],
                          traces["t"]).correlation

    assert correlation(0.08) >= 0.9
    assert correlation(0.2) <= 0.85


@dataclass(frozen=True)
class Site:
    """A scenario's plant on a ground twice as stiff and as damped as its machine file's, and
    ``selective_coupled_ground`` at 10:20 Hz: identifying (``design``) and told the site's
    ground (``told``)."""

    scenario: Scenario
    signals: pd.DataFrame
    design: dict
    told: dict

    def run(self, parameters: dict) -> pd.DataFrame:
        """The seat unit's outputs on the plant's recorded inputs."""
        u = self.signals[seat_input_columns(self.scenario.machine.n)].to_numpy(dtype=float)
        return run_seat(self.scenario.machine, u, parameters)

    def correlation(self, seat: pd.DataFrame) -> float:
        """The command's soil correlation against the plant's truth (recomputed here)."""
        return brute_feel(seat["seat_alpha"].to_numpy(),
                          self.signals["true_ddq1_soil"].to_numpy(),
                          self.signals["t"].to_numpy()).correlation


def _on_twice_its_ground(folder: Path, scenario: str, machine: str) -> Site:
    site = load_scenario(write_site_scenario(folder, 2.0, _scenario(folder, scenario, machine)))
    unit = unit_model("SalientSeat", site.machine)
    design = select_design(unit, "selective_coupled_ground").parameters | {
        "cond_pass_hz": CONDITIONING[0], "cond_stop_hz": CONDITIONING[1]}
    told = design | {"base_identify": 0, "k_b": site.ground.k_b, "c_b": site.ground.c_b}
    return Site(site, run_plant(site).signals, design, told)


@pytest.mark.parametrize("machine", sorted(MACHINES))
def test_an_outside_machine_finds_its_ground_as_the_shipped_one_does(folder, machine):
    """``selective_coupled_ground`` on each outside machine standing on a ground twice as
    stiff as its file's: within one paper cycle its feel comes within the issue's 0.02 of the
    same design told the ground (measured 0.001 on the 6 t machine, 0.002 on the 20 t one),
    because the identification's excitation threshold follows the machine's ground (a fixed
    3 kN·m left 0.030 and 0.033)."""
    site = _on_twice_its_ground(folder, "paper_cycle", machine)
    assert site.correlation(site.run(site.design)) >= site.correlation(site.run(site.told)) - 0.02


def test_a_lifted_edge_before_the_first_impact_teaches_the_ground(folder):
    """bucket_impact on the 20 t machine standing on twice its ground: in the half second
    before the bucket meets the ground its tracks' front edge lifts (down to 87 % of their
    length on the ground, the plant's own contact share), and on full contact the base never
    swings enough to tell its ground. While the estimate is starting it learns from that spell
    through the inverse of the tracks' one-sided law, so it meets the impact on the site's
    ground, not the file's (measured: ``k_b`` starts moving at 2.34 s, contact 0.90, and is at
    1.09 of the truth at the first contact, 2.90 s; learning on full contact alone, it was
    still the file's, 0.5, and moved at 7.7 s), and the feel comes within the issue's 0.02 of
    the design told the ground (measured 0.004; 0.062 learning on full contact alone, as
    measured with the earlier 0.9 margin on the kern)."""
    site = _on_twice_its_ground(folder, "bucket_impact", "big20")
    seat = site.run(site.design)
    k_est = seat["k_b_est"].to_numpy()
    k_file, k_site = site.scenario.machine.base.k_b, site.scenario.ground.k_b
    contact = site.signals["true_track_contact"].to_numpy()
    impact = int(np.argmax(site.signals["ground_contact"].to_numpy() > 0))
    moved = int(np.argmax(np.abs(k_est - k_file) > 0.01 * k_file))
    assert moved < impact
    assert contact[moved] < 1.0
    assert k_est[impact] == pytest.approx(k_site, rel=0.2)
    assert site.correlation(seat) >= site.correlation(site.run(site.told)) - 0.02
