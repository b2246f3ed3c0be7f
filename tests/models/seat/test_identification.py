"""The ground's identification (``base_identify``): against plants whose ground is known."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from harness.runs import Run
from harness.scenario import load_scenario
from harness.scores.feel import soil_feel
from harness.signals import seat_input_columns
from harness.simulation.direct import run_plant, run_seat
from models.fmu.registry import unit_model
from models.machine import load_machine
from models.seat.identification import (
    DAMPING_TOLD_ERROR,
    INNOVATION_TIME,
    SETTLE_TIME,
    damping_in_use,
    innovation_mean_square,
)
from models.seat.variables import STATUS_FADING, STATUS_GLITCH, STATUS_GROUND_SETTLING
from tests.helpers.fmu_support import build, open_slave, run_slave, vrs

FS = 200.0
MACHINE = load_machine()
K_FILE, C_FILE = MACHINE.base.k_b, MACHINE.base.c_b
#: Matched to the plant's force estimate (10 ms first-order lag), 10:20 Hz conditioning.
DESIGN = {"coupled": 1, "F_lag": 0.01, "cond_pass_hz": 10.0, "cond_stop_hz": 20.0,
          "base_identify": 1}
#: The seat's conditioning at the study's 1:3 Hz (the unit's default).
STUDY_CONDITIONING = {"cond_pass_hz": 1.0, "cond_stop_hz": 3.0}


@cache
def ground_run(factor: float, seconds: float = 40.0) -> Run:
    """paper_cycle's plant on a ground ``factor`` times as stiff and as damped."""
    scenario = replace(load_scenario("paper_cycle"), duration=seconds)
    return run_plant(scenario, overrides={"k_b": factor * K_FILE, "c_b": factor * C_FILE})


def ground_record(factor: float, seconds: float = 40.0) -> np.ndarray:
    """The seat unit's inputs of :func:`ground_run`."""
    run = ground_run(factor, seconds)
    return run.signals[seat_input_columns(MACHINE.n)].to_numpy(dtype=float)


def estimates(u: np.ndarray, overrides: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    seat = run_seat(MACHINE, u, DESIGN | (overrides or {}))
    return seat["k_b_est"].to_numpy(), seat["c_b_est"].to_numpy()


#: Bounds on the estimates' relative error: after the dig (12 s) to the end of the cycle, and at
#: its end (measured, ground 0.5× / 2×: k 2.1 % / 1.4 % and c 4.6 % / 2.7 % after the dig, k
#: 0.5 % / 0.5 % and c 2.2 % / 2.0 % at the end; from the gyro's form alone c was 8.1 % / 9.6 %
#: after the dig; beyond the issue's grounds, 0.3× / 3×: k 1.3 % / 1.6 % and c 4.4 % / 2.7 %
#: after the dig, k 0.2 % / 0.7 % and c 1.2 % / 2.6 % at the end). What they leave: the
#: payload's couple, which the plant's force estimate leaves out (1 to 3 % of the base's
#: equation during the carry), the damping torque's share of the equation, a fifth of the
#: elastic one at the rocking mode, so that every error of the equation weighs five times on
#: c_b, and the force estimate's noise in the drive.
AFTER_DIG = {"k": 0.03, "c": 0.08}
AT_END = {"k": 0.015, "c": 0.05}


@pytest.mark.parametrize("factor", [0.3, 0.5, 2.0, 3.0])
def test_soft_and_hard_ground_are_found_within_one_dig_cycle(factor):
    k, c = estimates(ground_record(factor))
    after_dig = slice(round(12.0 * FS), None)  # the dig is at 8-9 s; one cycle is 40 s
    k_error, c_error = k / (factor * K_FILE) - 1.0, c / (factor * C_FILE) - 1.0
    assert np.max(np.abs(k_error[after_dig])) <= AFTER_DIG["k"]
    assert np.max(np.abs(c_error[after_dig])) <= AFTER_DIG["c"]
    assert abs(k_error[-1]) <= AT_END["k"] and abs(c_error[-1]) <= AT_END["c"]
    # it started from the machine file's values, 50 % to 200 % off
    assert k[0] == K_FILE and c[0] == C_FILE


def _stiffness_errors(seed: int, overrides: dict) -> list[float]:
    """k_b's relative error at the end of clay_hard_dig on the stiff ground (2×) with the noise
    seed ``seed``, with the noise correction off and on, from the gyro's form of the base's
    equation (the one whose regressors hold the IMU's noise)."""
    run = run_plant(load_scenario("clay_hard_dig"),
                    overrides={"k_b": 2.0 * K_FILE, "c_b": 2.0 * C_FILE, "seed": seed}
                    | overrides)
    u = run.signals[seat_input_columns(MACHINE.n)].to_numpy(dtype=float)
    return [estimates(u, {"identify_noise_correction": on, "identify_pendulum": 0})[0][-1]
            / (2.0 * K_FILE) - 1.0 for on in (0, 1)]


def test_the_noise_correction_takes_the_imu_noises_pull_out_of_the_stiffness():
    """Least squares with the IMU's noise in its regressors leans toward zero: over eight noise
    seeds of clay_hard_dig on the stiff ground k_b ends 6.4 % low on average (±1.7 %); the
    bias-compensated estimate 1.3 % (±1.9 %; the mean of eight within ±3 %, about four standard
    errors of it). Without noise on the IMU the unit measures none and the correction changes
    nothing."""
    errors = np.array([_stiffness_errors(seed, {}) for seed in range(1, 9)])
    uncorrected, corrected = errors.mean(axis=0)
    assert uncorrected <= -0.045
    assert abs(corrected) <= 0.03
    off, on = _stiffness_errors(1, {"sigma_imu": 0.0, "imu_bias": 0.0})
    assert on == pytest.approx(off, abs=0.002)
    assert abs(on) <= 0.03


def test_a_noisier_imu_raises_the_excitation_it_learns_from():
    """The machine at rest with an IMU twice as noisy as the shipped one: the band-passed noise
    alone then swings more than ``identify_min_torque``'s default, and only the threshold's
    share of the measured noise (2.25 times its swing) keeps it from learning (with that share
    at 0 the estimate runs off to 0.17–0.26 of k_b); on paper_cycle's stiff ground the same IMU
    still learns the ground within 10 % (measured 0.1 %, 3.0 %)."""
    k, c = estimates(_at_rest(imu_noise=4e-3, seconds=60.0))
    assert np.all(k == K_FILE) and np.all(c == C_FILE)
    run = run_plant(load_scenario("paper_cycle"),
                    overrides={"k_b": 2.0 * K_FILE, "c_b": 2.0 * C_FILE, "sigma_imu": 4e-3})
    k, c = estimates(run.signals[seat_input_columns(MACHINE.n)].to_numpy(dtype=float))
    assert abs(k[-1] / (2.0 * K_FILE) - 1.0) <= 0.1
    assert abs(c[-1] / (2.0 * C_FILE) - 1.0) <= 0.1


def test_a_noisier_inclinometer_neither_teaches_it_at_rest_nor_keeps_it_from_learning():
    """The pendulum form's regressors hold the inclinometer's noise: the form's excitation must
    stand out of what the noise the unit measures on the reading gives there. With an
    inclinometer ten times as noisy as the shipped one (1 mrad per sample) the machine at rest
    for a minute teaches it nothing, and on paper_cycle's stiff ground the same inclinometer
    still lets it learn the ground within 10 % (measured −0.7 %, −4.2 %)."""
    k, c = estimates(_at_rest(seconds=60.0, inclinometer_noise=1e-3))
    assert np.all(k == K_FILE) and np.all(c == C_FILE)
    run = run_plant(load_scenario("paper_cycle"),
                    overrides={"k_b": 2.0 * K_FILE, "c_b": 2.0 * C_FILE,
                               "sigma_inclinometer": 1e-3})
    k, c = estimates(run.signals[seat_input_columns(MACHINE.n)].to_numpy(dtype=float))
    assert abs(k[-1] / (2.0 * K_FILE) - 1.0) <= 0.1
    assert abs(c[-1] / (2.0 * C_FILE) - 1.0) <= 0.1


@pytest.mark.parametrize("factor", [0.5, 2.0, 3.0])
def test_feel_on_an_identified_ground_is_the_feel_on_the_known_one(factor):
    """The soil's feel of the coupled design identifying the ground against the same design
    told the plant's ground in the first cycle, within the issue's 0.02, also on a ground three
    times the file's (measured 0.979 against 0.979 on 0.5×, 0.928 against 0.930 on 2×, 0.864
    against 0.877 on 3×, where the file's ground gives 0.922, 0.882 and 0.760). On the stiff
    grounds the reach-out before the dig rocks the base only slowly, and the pendulum form
    learns from it because its threshold is the inclinometer's noise, not the gyro's (with the
    gyro's noise as the threshold the estimate met the dig's first impact on the file's values
    and the feel was 0.921 on 2× and 0.830 on 3×)."""
    run = ground_run(factor)
    u = run.signals[seat_input_columns(MACHINE.n)].to_numpy(dtype=float)
    truth, t = run.signals["true_ddq1_soil"].to_numpy(), run.signals["t"].to_numpy()
    known = DESIGN | {"base_identify": 0, "k_b": factor * K_FILE, "c_b": factor * C_FILE}
    identified = soil_feel(run_seat(MACHINE, u, DESIGN)["seat_alpha"].to_numpy(), truth, t)
    told = soil_feel(run_seat(MACHINE, u, known)["seat_alpha"].to_numpy(), truth, t)
    assert identified.correlation >= told.correlation - 0.02
    # and better than the machine file's ground, which the unit would use otherwise
    on_file = soil_feel(run_seat(MACHINE, u, DESIGN | {"base_identify": 0})["seat_alpha"]
                        .to_numpy(), truth, t)
    assert identified.correlation >= on_file.correlation + 0.02


def _handed_over(seat) -> np.ndarray:
    return (seat["status"].to_numpy().astype(int) & STATUS_GROUND_SETTLING) != 0


def test_the_estimate_is_the_same_whatever_the_seat_s_conditioning():
    """The identification reads its own signal path (``identify_cond_pass_hz``, 10/20 Hz by
    default): with the seat's conditioning at the study's 1:3 Hz the estimates are those of the
    10:20 Hz unit, bit for bit, and the hand-over while they move (status bit 256) is that
    unit's as late as the seat's signals: the latency difference (from the ``latency``
    outputs, 0.267 s = 53.4 steps) plus 1.5 in steps of four, 14 ticks, its sample taken every
    fourth step (steps 3, 7, …) and read 14 takes later. A seat path slower by more than 1 s
    (0.2:0.6 Hz) takes it 50 ticks late, the line's length; an identification path slower
    than the seat's, at once."""
    u = ground_record(2.0, 20.0)
    own = run_seat(MACHINE, u, DESIGN)
    steps = np.arange(len(u))
    for pass_hz, ticks in ((1.0, 14), (0.2, 50)):
        seat = run_seat(MACHINE, u, DESIGN | {"cond_pass_hz": pass_hz,
                                              "cond_stop_hz": 3.0 * pass_hz})
        lead = (seat["latency"].iloc[-1] - own["latency"].iloc[-1]) * FS
        assert min(round((lead + 1.5) / 4.0), 50) == ticks
        for name in ("k_b_est", "c_b_est"):
            np.testing.assert_array_equal(seat[name].to_numpy(), own[name].to_numpy())
        taken = 4 * ((steps - 4) // 4) + 3 - 4 * (ticks - 1)  # the step its sample is from
        late = steps[taken >= 0]
        np.testing.assert_array_equal(_handed_over(seat)[late],
                                      _handed_over(own)[taken[taken >= 0]])
        assert _handed_over(own).any() and not _handed_over(seat)[: late[0]].any()
    slow = {"identify_cond_pass_hz": 1.0, "identify_cond_stop_hz": 3.0}
    both = run_seat(MACHINE, u, DESIGN | slow | STUDY_CONDITIONING)
    fast_seat = run_seat(MACHINE, u, DESIGN | slow)
    np.testing.assert_array_equal(fast_seat["c_b_est"].to_numpy(), both["c_b_est"].to_numpy())
    np.testing.assert_array_equal(_handed_over(fast_seat), _handed_over(both))


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_at_the_study_s_conditioning_the_ground_is_found_as_at_10_20_hz(factor):
    """bucket_impact at the unit's default conditioning (the study's 1:3 Hz, which attenuates
    the base's rocking by 8 to 23 dB): the identified ground ends within 10 % (measured k −0.3 %,
    c +2.0 % on 0.5×; −0.7 %, −5.3 % on 2×) and the feel within 0.02 of the design told the
    ground (0.463 against 0.422; 0.434 against 0.434). On one signal path shared with the seat
    the same runs ended c −63 % and +23 %, the soft ground's feel at 0.183."""
    scenario = load_scenario("bucket_impact")
    k_b, c_b = factor * K_FILE, factor * C_FILE
    run = run_plant(scenario, overrides={"k_b": k_b, "c_b": c_b})
    u = run.signals[seat_input_columns(MACHINE.n)].to_numpy(dtype=float)
    truth, t = run.signals["true_ddq1_soil"].to_numpy(), run.signals["t"].to_numpy()
    study = DESIGN | STUDY_CONDITIONING
    seat = run_seat(MACHINE, u, study)
    assert abs(seat["k_b_est"].iloc[-1] / k_b - 1.0) <= 0.1
    assert abs(seat["c_b_est"].iloc[-1] / c_b - 1.0) <= 0.1
    told = run_seat(MACHINE, u, study | {"base_identify": 0, "k_b": k_b, "c_b": c_b})
    assert (soil_feel(seat["seat_alpha"].to_numpy(), truth, t).correlation
            >= soil_feel(told["seat_alpha"].to_numpy(), truth, t).correlation - 0.02)


def test_over_a_shift_the_identified_ground_keeps_the_known_grounds_feel():
    """The first four 30 s cycles of shift_10min on the stiff ground (2×), where the first
    cycle's dig runs partly on the file's values: over them the identified design's soil
    correlation is within 0.02 of the design told the ground (measured 0.876 against 0.875,
    on the file's ground 0.830; over all twenty cycles 0.870 against 0.871)."""
    factor = 2.0
    run = run_plant(replace(load_scenario("shift_10min"), duration=120.0),
                    overrides={"k_b": factor * K_FILE, "c_b": factor * C_FILE})
    u = run.signals[seat_input_columns(MACHINE.n)].to_numpy(dtype=float)
    truth, t = run.signals["true_ddq1_soil"].to_numpy(), run.signals["t"].to_numpy()

    def correlation(design: dict) -> float:
        return soil_feel(run_seat(MACHINE, u, design)["seat_alpha"].to_numpy(), truth,
                         t).correlation

    told = correlation(DESIGN | {"base_identify": 0, "k_b": factor * K_FILE,
                                 "c_b": factor * C_FILE})
    assert correlation(DESIGN) >= told - 0.02
    assert correlation(DESIGN | {"base_identify": 0}) <= told - 0.03


def test_estimates_stay_within_their_bounds():
    k, c = estimates(ground_record(2.0), {"k_b_max": 1.5 * K_FILE, "c_b_min": 0.9 * C_FILE,
                                          "c_b_max": 1.2 * C_FILE})
    assert k.max() == pytest.approx(1.5 * K_FILE, rel=1e-12)
    assert c.max() <= 1.2 * C_FILE * (1 + 1e-12) and c.min() >= 0.9 * C_FILE * (1 - 1e-12)


@pytest.mark.parametrize("at", [0.5, 14.0])
def test_a_glitch_of_the_imu_is_held_out(at):
    """One sample of the IMU rate at 9.99 rad/s (within omega_seat_max, so no range check sees
    it), in the first second or after the dig: it would reach the integrated pitch and the
    regressors for seconds (k_b ended at 0.28 of the truth), or the noise measurement (it never
    learnt). Its second difference is far beyond what the measured noise allows, so it is held
    like a bad sample (status bit 512 on that sample only) and the estimate ends as without
    it, within 1 % (measured below 0.001 % and 0.02 %)."""
    u = ground_record(2.0)
    glitched = u.copy()
    k_at = round(at * FS)
    glitched[k_at, 6] = 9.99
    seat = run_seat(MACHINE, glitched, DESIGN)
    clean_k, clean_c = estimates(u)
    assert seat["k_b_est"].iloc[-1] == pytest.approx(clean_k[-1], rel=0.01)
    assert seat["c_b_est"].iloc[-1] == pytest.approx(clean_c[-1], rel=0.01)
    flagged = np.flatnonzero(seat["status"].to_numpy().astype(int) & STATUS_GLITCH)
    assert flagged.tolist() == [k_at]


def test_a_step_of_a_noise_free_imu_is_taken_one_sample_late_not_held():
    """A noise-free IMU (a slow 0.5 Hz swing, nothing to measure as noise: the glitch limit is
    its floor) that steps by 0.1 rad/s: the first sample of the new level is held as a glitch,
    the next is taken (a jump that stays is a step), and the unit goes on with good input (no
    glitch and no fading after that sample)."""
    steps = round(4.0 * FS)
    u = np.tile(np.r_[MACHINE.base.q_nominal, 0.0, -4e3, 0.0], (steps, 1))
    u[:, 6] = 0.01 * np.sin(2 * np.pi * 0.5 * np.arange(steps) / FS)
    jump = round(2.0 * FS)
    u[jump:, 6] += 0.1
    seat = run_seat(MACHINE, u, DESIGN | {"base_identify": 0})  # the check is the input's
    status = seat["status"].to_numpy().astype(int)
    assert np.flatnonzero(status & STATUS_GLITCH).tolist() == [jump]
    assert not np.any(status & STATUS_FADING)


def test_the_estimates_in_use_are_within_their_bounds_from_the_first_sample():
    """Bounds that leave out the machine file's values: the ground in use (and so the outputs)
    is the nearest bound until the first sample is learnt from, never the file's value."""
    k, c = estimates(ground_record(2.0, seconds=12.0),
                     {"k_b_min": 3.0 * K_FILE, "k_b_max": 30.0 * K_FILE, "c_b_min": 0.0,
                      "c_b_max": 0.0})
    assert k[0] == pytest.approx(3.0 * K_FILE, rel=1e-12)
    assert np.all(k >= 3.0 * K_FILE * (1 - 1e-12)) and np.all(c == 0.0)


def test_a_ground_without_damping_still_has_its_stiffness_learnt():
    """A machine file whose ground has no damping (``c_b = 0``, within its range) and bounds
    that keep it so: the damping the regression is relative to is floored (k_b × 1e-12 s), so
    k_b is still learnt (within 5 % on the stiff ground; measured 1.1 %) and c_b stays 0. Before,
    0/0 bounds silently kept the file's k_b for the whole run."""
    k, c = estimates(ground_record(2.0), {"c_b": 0.0, "c_b_min": 0.0, "c_b_max": 0.0})
    assert np.all(np.isfinite(k)) and np.all(c == 0.0)
    assert abs(k[-1] / (2.0 * K_FILE) - 1.0) <= 0.05


def test_without_identification_the_file_values_are_in_use():
    k, c = estimates(ground_record(2.0), {"base_identify": 0})
    assert np.all(k == K_FILE) and np.all(c == C_FILE)


def _at_rest(imu_noise: float = 2e-3, seconds: float = 20.0, seed: int = 8,
             inclinometer_noise: float = 1e-4) -> np.ndarray:
    """The seat unit's inputs of the machine at rest at its nominal pose: the shipped sensors'
    noise, the IMU's ``imu_noise`` (rad/s per sample) and bias 1 mrad/s, the inclinometer's
    ``inclinometer_noise`` (rad per sample)."""
    rng = np.random.default_rng(seed)
    steps = round(seconds * FS)
    u = np.tile(np.r_[MACHINE.base.q_nominal, 0.0, -4e3, 0.0], (steps, 1))
    u[:, :4] += rng.normal(scale=[inclinometer_noise, 5e-5, 5e-5, 5e-5], size=(steps, 4))
    u[:, 4:6] += rng.normal(scale=100.0, size=(steps, 2))
    u[:, 6] += 1e-3 + rng.normal(scale=imu_noise, size=steps)
    return u


@pytest.mark.parametrize("seed", [8, 2])
def test_a_machine_at_rest_does_not_teach_it(seed):
    """Constant pose and noise only, for a minute: no sample excites the base beyond the
    threshold (seed 2 reaches 1.7 times the noise's mean swing within it: a threshold of
    9e-5 rad instead of 1.2e-4 would learn from it)."""
    k, c = estimates(_at_rest(seconds=60.0, seed=seed))
    assert np.all(k == K_FILE) and np.all(c == C_FILE)


@pytest.mark.parametrize("fault", ["nan_angle", "frozen_imu"])
def test_bad_input_freezes_the_estimate_and_never_corrupts_it(fault):
    u = ground_record(2.0).copy()
    start, end = round(14.0 * FS), round(16.0 * FS)
    if fault == "nan_angle":
        u[start:end, 1] = np.nan
        first_bad = start
    else:
        u[start:end, 6] = u[start, 6]  # the IMU's rate freezes; everything else is live
        first_bad = start + 1  # the first repeated sample
    k, c = estimates(u)
    clean_k, _ = estimates(ground_record(2.0))
    np.testing.assert_array_equal(k[:first_bad], clean_k[:first_bad])
    # frozen from the first bad sample until the settling time of good input after the spell
    # (three conditioning latencies here: 0.30 s)
    latency = run_seat(MACHINE, u[:1], DESIGN)["latency"].iloc[0]
    settle = max(SETTLE_TIME, 3.0 * latency)
    assert settle == pytest.approx(0.303, abs=0.002)
    frozen = slice(first_bad, end + round(settle * FS) - 1)
    held_k, held_c = k[first_bad - 1], c[first_bad - 1]
    assert np.all(k[frozen] == held_k) and np.all(c[frozen] == held_c)
    assert np.all(np.isfinite(k)) and np.all(np.isfinite(c))
    # and it learns again, staying right
    assert np.any(k[end + round((settle + 0.5) * FS) :] != held_k)
    assert abs(k[-1] / (2.0 * K_FILE) - 1.0) <= AT_END["k"]


class SeatSlave:
    """The default machine's SalientSeat FMU (FMI 2.0, through fmpy) set to ``design``."""

    def __init__(self, design: dict = DESIGN) -> None:
        self.model = unit_model("SalientSeat", MACHINE)
        self.slave = open_slave(build(self.model)[1])
        self.fmu = self.slave.fmu
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        reals = {k: v for k, v in design.items() if k not in ("coupled", "base_identify")}
        self.fmu.setReal(vrs(self.model, reals), list(reals.values()))
        self.fmu.setBoolean(vrs(self.model, ["coupled", "base_identify"]), [True, True])
        self.fmu.exitInitializationMode()

    def run(self, u: np.ndarray, first: int, last: int) -> np.ndarray:
        return run_slave(self.slave, self.model, u[first:last], first)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.mark.parametrize(("stride", "k_bound", "c_bound"), [(2, 0.03, 0.10), (4, 0.06, 0.12)])
def test_a_master_stepping_slower_than_the_unit_still_teaches_it(stride, k_bound, c_bound):
    """An OEM master at 10 ms and 20 ms communication steps: the unit runs two or four internal
    steps on each step's inputs, which repeat by design, not as a frozen sensor would; the
    estimate of paper_cycle's stiff ground still comes within the bounds (measured k 0.8 % and
    c 6.1 % at 10 ms, 0.6 % and 9.1 % at 20 ms, where the master samples the rocking at 50 Hz;
    the pendulum form's regressors hold no gyro noise, and the gyro's form's noise measured
    between new samples is scaled by the hold; that form alone ended c 15 % off at 20 ms). A
    frozen IMU on the slower master still freezes the estimate."""
    u = ground_record(2.0)
    names = [v.name for v in unit_model("SalientSeat", MACHINE).outputs]
    frozen_from, frozen_to = round(14.0 * FS), round(16.0 * FS)
    u_frozen = u.copy()
    u_frozen[frozen_from:frozen_to, 6] = u[frozen_from, 6]
    runs = []
    for record in (u, u_frozen):
        seat = SeatSlave()
        runs.append(run_slave(seat.slave, seat.model, record, stride=stride))
        seat.close()
    k = runs[0][:, names.index("k_b_est")] / (2.0 * K_FILE) - 1.0
    c = runs[0][:, names.index("c_b_est")] / (2.0 * C_FILE) - 1.0
    assert abs(k[-1]) <= k_bound and abs(c[-1]) <= c_bound
    held = runs[1][frozen_from // stride + 1 : frozen_to // stride, names.index("k_b_est")]
    assert np.all(held == held[0]) and held[0] != K_FILE


@pytest.mark.parametrize("seat_conditioning", [{}, STUDY_CONDITIONING],
                         ids=["10:20", "1:3"])
def test_fmu_equals_the_direct_backend_with_every_new_option(seat_conditioning):
    """The FMU runs the same step: coupled, F_lag and the identification give the direct
    backend's outputs bit for bit, the seat's conditioning the identification's or the study's
    (two signal paths, the hand-over delayed)."""
    u = ground_record(2.0, seconds=12.0)
    design = DESIGN | seat_conditioning
    seat = SeatSlave(design)
    fmu_rows = seat.run(u, 0, len(u))
    seat.close()
    direct = run_seat(MACHINE, u, design).to_numpy()
    np.testing.assert_array_equal(fmu_rows, direct)


def test_fmu_state_restore_includes_the_estimate():
    """getFMUstate / setFMUstate (and serialization) carry the identification: a run restored
    mid-way repeats the estimates of the uninterrupted run bit for bit."""
    u = ground_record(2.0, seconds=14.0)
    seat = SeatSlave()
    names = [v.name for v in seat.model.outputs]
    columns = [names.index("k_b_est"), names.index("c_b_est")]
    middle = round(9.0 * FS)
    seat.run(u, 0, middle)
    state = seat.fmu.getFMUstate()
    blob = seat.fmu.serializeFMUstate(state)
    straight = seat.run(u, middle, len(u))[:, columns]
    seat.fmu.setFMUstate(state)
    again = seat.run(u, middle, len(u))[:, columns]
    seat.fmu.setFMUstate(seat.fmu.deSerializeFMUstate(blob))
    from_blob = seat.run(u, middle, len(u))[:, columns]
    seat.close()
    np.testing.assert_array_equal(again, straight)
    np.testing.assert_array_equal(from_blob, straight)
    # it did learn meanwhile: from the file's value, half the ground's, to within 3 % (0.8 %)
    assert abs(straight[-1, 0] / (2.0 * K_FILE) - 1.0) <= 0.03


#: Process B of the test below: a fresh interpreter loads the FMU, leaves every parameter at
#: its default (a told ground), restores the serialized state and steps on.
_RESTORE_ELSEWHERE = """
import sys
import numpy as np
from models.fmu.registry import unit_model
from models.machine import load_machine
from tests.helpers.fmu_support import open_slave, run_slave, start
folder, first = sys.argv[1], int(sys.argv[2])
model = unit_model("SalientSeat", load_machine())
slave = open_slave(sys.argv[3], "restored")
start(slave)
with open(folder + "/state.bin", "rb") as f:
    slave.fmu.setFMUstate(slave.fmu.deSerializeFMUstate(f.read()))
u = np.load(folder + "/inputs.npy")
np.save(folder + "/outputs.npy", run_slave(slave, model, u, first))
"""


def test_an_identifying_state_continues_in_another_process(tmp_path):
    """An OEM master that saves the unit's serialized state and restores it in another process,
    into an instance left at the defaults (``base_identify`` false): the state holds the
    parameters, so the restored unit identifies on, and its outputs after the restore are the
    uninterrupted run's, bit for bit."""
    u = ground_record(2.0, seconds=14.0)
    seat = SeatSlave()
    middle = round(9.0 * FS)
    seat.run(u, 0, middle)
    (tmp_path / "state.bin").write_bytes(
        bytes(seat.fmu.serializeFMUstate(seat.fmu.getFMUstate())))
    straight = seat.run(u, middle, len(u))
    seat.close()
    np.save(tmp_path / "inputs.npy", u[middle:])
    root = Path(__file__).resolve().parents[3]
    unzipped = build(seat.model)[1]
    subprocess.run([sys.executable, "-c", _RESTORE_ELSEWHERE, str(tmp_path), str(middle),
                    str(unzipped)], check=True, cwd=root)
    restored = np.load(tmp_path / "outputs.npy")
    np.testing.assert_array_equal(restored, straight)
    k = [v.name for v in seat.model.outputs].index("k_b_est")
    assert straight[-1, k] != K_FILE  # the run it continues identifies


def test_while_the_estimate_moves_the_soil_s_part_goes_to_the_imu_in_proportion():
    """``identify_settle_rate``: the soil's part of the command is ``(1 − u)`` of the coupled
    model's plus ``u`` of ``w_ext · alpha_imu``, ``u = min(1, ρ / rate)`` with ``ρ`` the
    estimate's ``|Δ ln k_b| / h`` smoothed to first order over 0.1 s. Recomputed here from the
    unit's own ``k_b_est`` output with numpy: the command with the hand-over is that blend of
    the command without it and the IMU's acceleration (the estimate itself does not depend on
    it), and the hand-over is at work only around the estimate's jumps."""
    u = ground_record(2.0)
    rate = 3.0
    with_it = run_seat(MACHINE, u, DESIGN | {"identify_settle_rate": rate})
    without = run_seat(MACHINE, u, DESIGN | {"identify_settle_rate": 0.0})
    k = with_it["k_b_est"].to_numpy()
    np.testing.assert_array_equal(k, without["k_b_est"].to_numpy())
    change = np.abs(np.diff(np.log(k), prepend=np.log(k[0]))) * FS
    smoothed = np.zeros_like(change)
    for i in range(1, change.size):
        smoothed[i] = smoothed[i - 1] + (1.0 / (0.1 * FS)) * (change[i] - smoothed[i - 1])
    share = np.minimum(1.0, smoothed / rate)
    expected = ((1.0 - share) * without["alpha_sel"].to_numpy()
                + share * without["alpha_imu"].to_numpy())
    got = with_it["alpha_sel"].to_numpy()
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    assert 0.0 < np.mean(share > 0.01) < 0.1 and share.max() == 1.0
    # status bit 256 says so wherever at least 1 % of the soil's part comes from the IMU
    reported = (with_it["status"].to_numpy().astype(int) & STATUS_GROUND_SETTLING) > 0
    clear = np.abs(share - 0.01) > 1e-9  # the recomputation's rounding aside
    np.testing.assert_array_equal(reported[clear], (share >= 0.01)[clear])
    assert not ((without["status"].to_numpy().astype(int) & STATUS_GROUND_SETTLING) > 0).any()


def test_a_burst_that_tells_the_stiffness_leaves_the_damping_on_the_file_s_until_it_is_told():
    """bucket_impact's soft ground (0.5×), noise seed 4, at the study's conditioning: the
    impact's burst of rocking (2.3–2.5 s) tells the stiffness (measured within 1 %) and leaves
    the damping's estimate 27 % low, its relative standard error 0.33, before the lift holds the
    estimate until 7.5 s. The damping in use stays the file's, twice the ground's, until the
    data tell it, and the feel is within 0.02 of the design told the ground (measured 0.461
    against 0.412; with the burst's damping in use, 0.372)."""
    scenario = load_scenario("bucket_impact")
    k_b, c_b = 0.5 * K_FILE, 0.5 * C_FILE
    run = run_plant(scenario, overrides={"k_b": k_b, "c_b": c_b, "seed": 4})
    u = run.signals[seat_input_columns(MACHINE.n)].to_numpy(dtype=float)
    truth, t = run.signals["true_ddq1_soil"].to_numpy(), run.signals["t"].to_numpy()
    study = DESIGN | STUDY_CONDITIONING
    seat = run_seat(MACHINE, u, study)
    k, c = seat["k_b_est"].to_numpy(), seat["c_b_est"].to_numpy()
    lift = (t >= 3.0) & (t <= 7.0)
    assert np.all(np.abs(k[lift] / k_b - 1.0) <= 0.05)
    assert np.all(c[lift] == C_FILE)
    assert abs(k[-1] / k_b - 1.0) <= 0.1 and abs(c[-1] / c_b - 1.0) <= 0.1
    told = run_seat(MACHINE, u, study | {"base_identify": 0, "k_b": k_b, "c_b": c_b})
    assert (soil_feel(seat["seat_alpha"].to_numpy(), truth, t).correlation
            >= soil_feel(told["seat_alpha"].to_numpy(), truth, t).correlation - 0.02)


def test_the_damping_s_standard_error_is_the_least_squares_one():
    """The Bayesian reading of least squares from ``P = I``, recomputed here with numpy: with
    the true ``ϑ`` drawn around the start with covariance ``σ² I`` and white data
    ``y = φᵀϑ + σ ε``, every innovation has variance ``σ² (1 + φᵀPφ)`` and the estimate's
    error covariance is ``σ² P``. So over 20 000 trials of eight samples (where ``φᵀPφ`` is of
    order 1, and an innovation not normalised would read 1.5 to 2 times ``σ²``) the normalised
    innovation's running mean square (:func:`innovation_mean_square`) is ``σ²`` and
    ``σ_e² P_cc`` the damping's mean square error: the standard error the told damping's
    threshold rests on (the band's samples are not white, which the threshold was chosen
    against)."""
    trials, samples, sigma, h = 20000, 8, 0.3, INNOVATION_TIME / 4.0
    rng = np.random.default_rng(3)
    ms, e, pred, learnt, learning = (ca.SX.sym(n) for n in ("ms", "e", "pred", "learnt", "on"))
    mean_square = ca.Function("ms", [ms, learnt, e, pred, learning],
                              [innovation_mean_square(ms, learnt > 0.5, e, pred, learning > 0.5,
                                                      h)]).map(trials)
    truth = sigma * rng.normal(size=(trials, 2))
    theta = np.zeros((trials, 2))
    cov = np.tile(np.eye(2), (trials, 1, 1))
    running = np.zeros(trials)
    for i in range(samples):
        phi = rng.normal(size=(trials, 2)) * [1.0, 0.4]
        y = np.einsum("ti,ti->t", phi, truth) + sigma * rng.normal(size=trials)
        P_phi = np.einsum("tij,tj->ti", cov, phi)
        predicted = 1.0 + np.einsum("ti,ti->t", phi, P_phi)
        error = y - np.einsum("ti,ti->t", phi, theta)
        running = np.asarray(mean_square(running, float(i > 0), error, predicted, 1.0)).ravel()
        gain = P_phi / predicted[:, None]
        theta += gain * error[:, None]
        cov -= np.einsum("ti,tj->tij", gain, P_phi)
    np.testing.assert_allclose(running.mean(), sigma**2, rtol=0.03)
    damping_error = np.mean((theta[:, 1] - truth[:, 1]) ** 2)
    np.testing.assert_allclose(np.mean(running * cov[:, 1, 1]), damping_error, rtol=0.05)


def test_the_damping_in_use_is_the_larger_until_told_then_the_estimate():
    """:func:`damping_in_use` by its rule: untold, the larger of the estimate and the prior's
    (1), within the upper bound; told once the relative standard error is below
    :data:`DAMPING_TOLD_ERROR`, and told it stays; and the error's mean square stays finite."""
    bounds = ca.DM([0.1, 10.0, 0.1, 10.0])

    def in_use(c, told_before, learnt, innovation, cov_cc, bounds=bounds):
        used, told = damping_in_use(ca.DM(c), ca.DM(told_before), ca.DM(learnt),
                                    ca.DM(innovation), ca.DM(cov_cc), bounds)
        return float(used), bool(told)

    limit = DAMPING_TOLD_ERROR**2
    assert in_use(0.64, 0, 1, 1.0, 1.01 * limit * 0.64**2) == (1.0, False)
    assert in_use(0.64, 0, 1, 1.0, 0.99 * limit * 0.64**2) == (0.64, True)
    assert in_use(1.6, 0, 1, 1.0, 1.0) == (1.6, False)
    assert in_use(0.64, 0, 0, 0.0, 0.0) == (1.0, False)  # nothing learnt yet
    assert in_use(0.64, 1, 1, 1.0, 1.0) == (0.64, True)  # told stays told
    assert in_use(0.5, 0, 1, 1.0, 1.0, ca.DM([0.1, 10.0, 0.1, 0.8])) == (0.8, False)
    # an error whose square overflows leaves the innovation's mean square finite
    for error in (1e200, -1e200):
        mean = float(innovation_mean_square(ca.DM(1.0), ca.DM(1), ca.DM(error), ca.DM(1.0),
                                            ca.DM(1), 0.005))
        assert np.isfinite(mean) and mean > 1e297
