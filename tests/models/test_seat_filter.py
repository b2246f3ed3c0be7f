"""The SalientSeat step function (CasADi, evaluated in Python): physics, filters, safety."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest
from scipy import signal

from harness.scenario import load_scenario
from harness.signals import seat_input_columns
from harness.simulation.direct import run_plant, run_seat
from models.conditioning.online import MAX_ORDER
from models.fmu.registry import unit_model
from models.fmu.step_model import StepModel
from models.machine import Base, Link, Machine, Seat, load_machine
from models.native import SequentialEvaluator
from models.seat.variables import (
    STATUS_CONDITIONING_ADJUSTED,
    STATUS_FADING,
    STATUS_INTERNAL,
    STATUS_LIMITED,
    STATUS_NONFINITE,
    STATUS_OUT_OF_RANGE,
    STATUS_STALE,
)
from models.seat_filter import GROWTH_LIMIT, seat_filter_model, state_layout
from tests.helpers.compliant_base import compliant_base_record
from tests.helpers.conditioning_reference import causal_conditioned, online_design
from tests.helpers.feel_reference import brute_feel
from tests.helpers.fmu_support import build, open_slave, run_slave, start, vrs

FS = 200.0


@cache
def default_unit() -> StepModel:
    return unit_model("SalientSeat", load_machine())


_EVALUATORS: dict[int, tuple[StepModel, SequentialEvaluator]] = {}


def simulate(unit: StepModel, u: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
    """``unit.simulate`` as generated C (:mod:`models.native`): the same function, faster."""
    if id(unit) not in _EVALUATORS:
        _EVALUATORS[id(unit)] = (unit, SequentialEvaluator(unit.step))
    p = unit.default_parameters() if p is None else p
    x0, c = (np.asarray(v.full()).ravel() for v in unit.init(p))
    return _EVALUATORS[id(unit)][1](x0, np.atleast_2d(u), p, c)[1]


@cache
def record(force_scale: float = 1.0):
    return compliant_base_record(load_machine(), 20.0, force_scale)


def inputs(rec) -> np.ndarray:
    return np.column_stack([rec.q, rec.F, rec.dq[:, 0]])


def out(unit: StepModel, y: np.ndarray, name: str) -> np.ndarray:
    return y[:, [v.name for v in unit.outputs].index(name)]


# ---------------------------------------------------------------- the estimator's physics


@pytest.mark.parametrize(("pass_hz", "stop_hz", "minimum"), [(10.0, 20.0, 0.95), (1.0, 3.0, 0.95)])
def test_alpha_total_tracks_the_true_seat_acceleration(pass_hz, stop_hz, minimum):
    unit = default_unit()
    rec = record()
    p = unit.parameter_vector({"cond_pass_hz": pass_hz, "cond_stop_hz": stop_hz})
    y = simulate(unit, inputs(rec), p)
    truth = causal_conditioned(rec.ddq[:, 0], pass_hz, stop_hz)
    settled = slice(400, None)
    corr = np.corrcoef(out(unit, y, "alpha_total")[settled], truth[settled])[0, 1]
    assert corr >= minimum
    # and the IMU path is the same conditioning of the measured rate's derivative
    corr_imu = np.corrcoef(out(unit, y, "alpha_imu")[settled], truth[settled])[0, 1]
    assert corr_imu >= 0.999


def test_paper_design_without_bucket_force_commands_nothing():
    unit = default_unit()
    rec = record(0.0)
    y = simulate(unit, inputs(rec))  # defaults: w_ext = 1, all other weights 0
    for name in ("seat_alpha", "seat_omega", "seat_theta", "alpha_sel"):
        assert np.max(np.abs(out(unit, y, name))) == 0.0
    assert np.max(np.abs(out(unit, y, "alpha_total"))) > 0.05


def test_selected_acceleration_is_a_superposition_of_single_sources():
    unit = default_unit()
    rec = record()
    u = inputs(rec)[:2000]
    names = [v.name for v in unit.parameters if v.name.startswith("w_")]
    fixed = {"I_b": 0.0, "cond_pass_hz": 10.0, "cond_stop_hz": 20.0}
    total = None
    for name in names:
        weights = dict.fromkeys(names, 0.0) | {name: 1.0}
        y = simulate(unit, u, unit.parameter_vector(fixed | weights))
        part = out(unit, y, "alpha_sel")
        total = part if total is None else total + part
    y_all = simulate(unit, u, unit.parameter_vector(fixed | dict.fromkeys(names, 1.0)))
    scale = np.max(np.abs(out(unit, y_all, "alpha_total")))
    np.testing.assert_allclose(total, out(unit, y_all, "alpha_total"), atol=1e-9 * scale)
    np.testing.assert_allclose(out(unit, y_all, "alpha_sel"), out(unit, y_all, "alpha_total"),
                               atol=1e-12 * scale)


def one_link_machine() -> Machine:
    link = Link("arm", (2.0, 0.0), (1.0, 0.0), 100.0, 10.0, -3.0, 3.0)
    return Machine("one", 9.81, (link,), Base(4e5, 2e3, 0.0, (0.0,)), Seat((0.0, 1.0)))


def test_seat_transfer_matches_H_of_s_on_a_tone():
    """A tone of bucket force on a one-link arm: |alpha_sel| = |LP| |H(jω)| |d|
    (models/README.md §4)."""
    unit = seat_filter_model(one_link_machine())
    k_b, c_b, I_b = 4e5, 2e3, 500.0
    f = 3.0
    t = np.arange(6000) / FS
    F_y = 1e3 * np.sin(2 * np.pi * f * t)
    u = np.column_stack([np.zeros_like(t), np.zeros_like(t), F_y, np.zeros_like(t)])
    p = unit.parameter_vector({"I_b": I_b, "k_b": k_b, "c_b": c_b, "cond_pass_hz": 40.0,
                               "cond_stop_hz": 80.0, "m[1]": 1e-6, "I[1]": 1e-9,
                               "stale_time": 0.0, "gravity": 0.0})
    y = simulate(unit, u, p)
    s = 2j * np.pi * f
    H = s**2 / (I_b * s**2 + c_b * s + k_b)
    lp = np.abs(signal.sosfreqz(online_design(40.0, 80.0), worN=[f], fs=FS)[1][0])
    d_amplitude = 2.0 * 1e3  # tau_ex1 = −(x F_y − y F_x) with the tip at (2, 0)
    tail = out(unit, y, "alpha_sel")[-2000:]
    measured = 0.5 * (tail.max() - tail.min())
    assert measured == pytest.approx(lp * abs(H) * d_amplitude, rel=5e-3)


# ---------------------------------------------------------------- online filters


@pytest.mark.parametrize(("pass_hz", "stop_hz"), [(1.0, 3.0), (10.0, 20.0), (5.0, 40.0)])
def test_online_conditioning_is_scipys_filter_then_the_delayed_stencil(pass_hz, stop_hz):
    unit = default_unit()
    p = unit.parameter_vector({"cond_pass_hz": pass_hz, "cond_stop_hz": stop_hz})
    rng = np.random.default_rng(4)
    omega = np.cumsum(rng.normal(size=1200)) * 1e-3
    u = np.zeros((omega.size, 7))
    u[:, 1:4] = [0.7, -1.7, -1.0]
    u[:, 6] = omega
    y = simulate(unit, u, p)
    # independent reference: scipy's design run forward from rest at the first sample,
    # the nine-point stencil on the last nine samples, then 4 more samples of delay
    sos = online_design(pass_hz, stop_hz)
    smooth, _ = signal.sosfilt(sos, omega, zi=signal.sosfilt_zi(sos) * omega[0])
    padded = np.concatenate([np.full(8, smooth[0]), smooth])
    stencil = np.array([3, -32, 168, -672, 0, 672, -168, 32, -3]) / 840.0
    rate = np.array([stencil @ padded[k : k + 9] for k in range(omega.size)]) * FS
    expected = np.concatenate([np.zeros(4), rate[:-4]])
    scale = np.max(np.abs(expected))
    np.testing.assert_allclose(out(unit, y, "alpha_imu"), expected, atol=1e-9 * scale)
    assert out(unit, y, "cond_order")[0] == signal.buttord(pass_hz, stop_hz, 3.0, 25.0, fs=FS)[0]
    _, delay = signal.group_delay(signal.sos2tf(sos), w=[1e-4], fs=FS)
    assert out(unit, y, "latency")[0] == pytest.approx(delay[0] / FS + 8 / FS, rel=1e-4)


def test_conditioning_order_is_capped_and_reported():
    unit = default_unit()
    y = simulate(unit, np.tile([0.0, 0.7, -1.7, -1.0, 0.0, 0.0, 0.0], (3, 1)),
                      unit.parameter_vector({"cond_pass_hz": 1.0, "cond_stop_hz": 1.2}))
    assert out(unit, y, "cond_order")[0] == MAX_ORDER
    assert int(out(unit, y, "status")[0]) & STATUS_CONDITIONING_ADJUSTED
    # the corner is placed for the capped order (3 dB at the 1 Hz pass edge); the DC group
    # delay of an order-8 Butterworth in closed form: Σ_k 2 sin((2k−1)π/16) / ω_c
    omega_c = 2 * FS * (10**0.3 - 1) ** (-1 / 16) * np.tan(np.pi * 1.0 / FS)
    delay = sum(2 * np.sin((2 * k - 1) * np.pi / 16) for k in range(1, 5)) / omega_c
    assert out(unit, y, "latency")[0] == pytest.approx(delay + 8 / FS, rel=1e-9)


def test_the_identification_s_conditioning_is_reported_when_it_is_adjusted_and_in_use():
    """The identification's own low-pass (``identify_cond_pass_hz``/``identify_cond_stop_hz``)
    is designed as the seat's: edges asking for more than order 8 set status bit 32 while
    ``base_identify`` reads that path, and leave it clear while it does not; the seat's own
    conditioning (``cond_order``, ``latency``) is the same either way."""
    unit = default_unit()
    u = np.tile([0.0, 0.7, -1.7, -1.0, 0.0, 0.0, 0.0], (3, 1))
    steep = {"identify_cond_pass_hz": 10.0, "identify_cond_stop_hz": 11.0}
    outputs = {}
    for on in (0, 1):
        y = simulate(unit, u, unit.parameter_vector(steep | {"base_identify": on}))
        outputs[on] = y
        assert bool(int(out(unit, y, "status")[0]) & STATUS_CONDITIONING_ADJUSTED) == bool(on)
    for name in ("cond_order", "latency"):
        assert out(unit, outputs[0], name)[0] == out(unit, outputs[1], name)[0]
    assert signal.buttord(10.0, 11.0, 3.0, 25.0, fs=FS)[0] > MAX_ORDER


@pytest.mark.parametrize(("pass_hz", "stop_hz"), [(10.0, 3.0), (90.0, 3.0), (5.0, 5.0)])
def test_inconsistent_edges_use_three_times_the_pass_edge_and_say_so(pass_hz, stop_hz):
    unit = default_unit()
    u = np.tile([0.0, 0.7, -1.7, -1.0, 0.0, 0.0, 0.0], (3, 1))
    y = simulate(unit, u, unit.parameter_vector({"cond_pass_hz": pass_hz, "cond_stop_hz": stop_hz}))
    assert int(out(unit, y, "status")[0]) & STATUS_CONDITIONING_ADJUSTED
    assert np.all(np.isfinite(y))
    stop = min(3 * pass_hz, 0.495 * FS)
    order = min(signal.buttord(pass_hz, stop, 3.0, 25.0, fs=FS)[0], MAX_ORDER)
    assert out(unit, y, "cond_order")[0] == order


def imu_ramp(alpha: float, seconds: float = 30.0) -> np.ndarray:
    t = np.arange(round(seconds * FS)) / FS
    u = np.zeros((t.size, 7))
    u[:, 1:4] = [0.7, -1.7, -1.0]
    u[:, 6] = alpha * t
    return u


def test_washout_steady_state_of_a_constant_acceleration():
    unit = default_unit()
    alpha = 0.02
    y = simulate(unit, imu_ramp(alpha), unit.parameter_vector({"source_mode": 1}))
    wash = 2 * np.pi * 0.3
    assert out(unit, y, "seat_alpha")[-1] == pytest.approx(alpha, rel=1e-6)
    assert out(unit, y, "seat_omega")[-1] == pytest.approx(alpha / wash, rel=1e-2)
    assert out(unit, y, "seat_theta")[-1] == pytest.approx(alpha / wash**2, rel=2e-2)


def test_limits_hold_and_are_reported():
    unit = default_unit()
    y = simulate(unit, imu_ramp(0.3, 12.0), unit.parameter_vector(
        {"source_mode": 1, "washout_hz": 0.0, "omega_max": 0.5, "theta_max": 0.17}))
    assert np.max(np.abs(out(unit, y, "seat_omega"))) <= 0.5
    assert np.max(np.abs(out(unit, y, "seat_theta"))) == pytest.approx(0.17)
    assert int(out(unit, y, "status")[-1]) & STATUS_LIMITED


@pytest.mark.parametrize("f", [1.0, 4.0, 4.5, 5.0, 8.0])
def test_bandstop_has_the_prewarped_analog_response(f):
    """|H_bs| at f equals the analog band-stop at the pre-warped frequency (bilinear)."""
    unit = default_unit()
    t = np.arange(4000) / FS
    u = np.zeros((t.size, 7))
    u[:, 1:4] = [0.7, -1.7, -1.0]
    u[:, 6] = 0.01 * np.sin(2 * np.pi * f * t)
    base = {"source_mode": 1, "cond_pass_hz": 20.0, "cond_stop_hz": 40.0}
    plain = out(unit, simulate(unit, u, unit.parameter_vector(base)), "alpha_sel")[-1000:]
    stopped = out(unit, simulate(unit, u, unit.parameter_vector(base | {"bandstop": 1})),
                  "alpha_sel")[-1000:]
    warp = lambda hz: 2 * FS * np.tan(np.pi * hz / FS)  # noqa: E731
    w1, w2, w = warp(4.0), warp(5.0), warp(f)
    expected = abs(w1 * w2 - w**2) / abs(complex(w1 * w2 - w**2, (w2 - w1) * w))
    assert np.std(stopped) / np.std(plain) == pytest.approx(expected, rel=0.02, abs=2e-3)


# ---------------------------------------------------------------- the safety stage


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e30])
@pytest.mark.parametrize("channel", range(7))
def test_bad_input_never_reaches_the_outputs_and_the_filter_recovers(bad, channel):
    unit = default_unit()
    rec = record()
    u = inputs(rec)[:2400].copy()
    p = unit.parameter_vector({"w_acc[2]": 1.0, "w_vel[3]": 1.0})
    clean = simulate(unit, u, p)
    u[800:1000, channel] = bad  # one second of garbage
    y = simulate(unit, u, p)
    assert np.all(np.isfinite(y))
    limits = {"seat_alpha": 10.0, "seat_omega": 0.5, "seat_theta": 0.17}
    for name, limit in limits.items():
        assert np.max(np.abs(out(unit, y, name))) <= limit
    status = out(unit, y, "status").astype(int)
    expected = STATUS_NONFINITE if not np.isfinite(bad) else STATUS_OUT_OF_RANGE
    assert np.all(status[800:1000] & expected)
    assert np.all(status[850:1000] & STATUS_FADING)
    assert np.all(status[1000:] & (STATUS_NONFINITE | STATUS_OUT_OF_RANGE) == 0)
    # recovered: the command re-converges to the clean run's once the filters settle
    tail = slice(2000, None)
    scale = np.max(np.abs(out(unit, clean, "seat_alpha")[tail])) + 1e-9
    err = np.max(np.abs(out(unit, y, "seat_alpha")[tail] - out(unit, clean, "seat_alpha")[tail]))
    assert err <= 0.05 * scale


def test_stale_inputs_fade_the_command():
    unit = default_unit()
    rec = record()
    u = inputs(rec)[:1600].copy()
    u[600:] = u[600]  # the sensors freeze
    y = simulate(unit, u, unit.parameter_vector({"stale_time": 0.5, "hold_time": 0.2}))
    status = out(unit, y, "status").astype(int)
    assert not np.any(status[:699] & STATUS_STALE)
    assert np.all(status[700:] & STATUS_STALE)
    assert np.all(status[741:] & STATUS_FADING)
    # fade over 1 s after 0.5 s stale + 0.2 s hold: zero acceleration command at the end
    assert out(unit, y, "seat_alpha")[-1] == 0.0


# ---------------------------------------------------------------- the bucket force's lag


#: The plant's departures from the unit's linear model, taken out so that the test sees the
#: force's lag alone: tracks long enough that no edge lifts (the unit's base is the contact's
#: small-motion limit) and the payload's weight at the tip (on the bucket link the reported
#: force leaves out the payload's couple, which costs 4 % of gain on this record).
LINEAR_PLANT = {"track_length": 8.0, "payload_on_link": 0.0}


@cache
def lagged_force_record(lag: float):
    """14 s of paper_cycle (the dig at 8-9 s) with the force estimate ``lag`` seconds late
    (first order, as the plant's sensor); lag 0 is the plant's true force."""
    scenario = replace(load_scenario("paper_cycle"), duration=14.0)
    run = run_plant(scenario, overrides={"force_lag": max(lag, 0.01)} | LINEAR_PLANT)
    u = run.signals[seat_input_columns(4)].to_numpy(dtype=float, copy=True)
    if lag == 0.0:
        u[:, 4:6] = run.signals[["true_F_x", "true_F_y"]].to_numpy()
    return u, run.signals["true_ddq1"].to_numpy()


def lagged_truth(x: np.ndarray, lag: float, restore: bool = True) -> np.ndarray:
    """The true seat acceleration through what the unit does to every signal: the all-pass
    delay ``(1 − τs/2)/(1 + τs/2)`` (with ``F_lag_restore``) or the first-order lag
    ``1/(τs + 1)`` (without; each scipy's bilinear transform), the 10:20 Hz low-pass, 8
    samples."""
    if lag > 0:
        num, den = ([-0.5 * lag, 1.0], [0.5 * lag, 1.0]) if restore else ([1.0], [lag, 1.0])
        b, a = signal.bilinear(num, den, fs=FS)
        x = signal.lfilter(b, a, x, zi=signal.lfilter_zi(b, a) * x[0])[0]
    return causal_conditioned(x, 10.0, 20.0)


#: The unmatched estimate's least overestimate per force lag (measured +4.5 %, +15 %, +21 %).
UNMATCHED_GAIN_MIN = {0.01: 1.04, 0.03: 1.13, 0.05: 1.20}


@pytest.mark.parametrize("restore", [True, False])
@pytest.mark.parametrize("lag", [0.0, 0.01, 0.03, 0.05])
def test_matched_force_lag_keeps_the_estimate_true(lag, restore):
    """With F_lag set to the force estimate's lag, alpha_total's least-squares gain against the
    truth on the same time base stays within 3 % with the lag undone on the force (the truth
    through the all-pass delay: measured 0.06 %, 0.06 %, 1.0 % and 2.0 % high at 0 … 50 ms) and
    within 1 % without (the truth through the lag too: 0.06 % with the true force, 0.5 to 0.9 %
    low with the lagged estimate); without F_lag the lagged force overestimates the seat's
    acceleration, the more the later it is."""
    u, truth = lagged_force_record(lag)
    settled = slice(400, None)

    def gain(f_lag: float) -> float:
        seat = run_seat(load_machine(), u, {"cond_pass_hz": 10.0, "cond_stop_hz": 20.0,
                                            "F_lag": f_lag, "F_lag_restore": int(restore)})
        estimate = seat["alpha_total"].to_numpy()[settled]
        reference = lagged_truth(truth, f_lag, restore)[settled]
        return float(estimate @ reference / (reference @ reference))

    assert gain(lag) == pytest.approx(1.0, abs=0.03 if restore else 0.01)
    if lag > 0.0:
        assert gain(0.0) >= UNMATCHED_GAIN_MIN[lag]


@pytest.mark.parametrize("lag", [0.03, 0.05])
def test_the_coupled_design_keeps_the_soil_s_size_behind_a_late_force_estimate(lag):
    """paper_cycle with the plant's force estimate 30 or 50 ms late and ``F_lag`` matched:
    ``selective_coupled``'s command against the soil's own effect on the seat
    (``true_ddq1_soil``, its best lag recomputed here) keeps the truth's size within 5 % with
    the lag undone on the force (measured 0.988 and 0.987); with the joint signals lagged
    instead it is 10 % small or more (0.886 and 0.785)."""
    run = run_plant(load_scenario("paper_cycle"), overrides={"force_lag": lag})
    u = run.signals[seat_input_columns(4)].to_numpy(dtype=float)
    truth, t = run.signals["true_ddq1_soil"].to_numpy(), run.signals["t"].to_numpy()

    def gain(restore: int) -> float:
        seat = run_seat(load_machine(), u, {"coupled": 1, "w_ext": 1.0, "F_lag": lag,
                                            "F_lag_restore": restore,
                                            "cond_pass_hz": 10.0, "cond_stop_hz": 20.0})
        return brute_feel(seat["seat_alpha"].to_numpy(), truth, t).gain

    assert gain(1) == pytest.approx(1.0, abs=0.05)
    assert gain(0) <= 0.9


@pytest.mark.parametrize("f_lag", [0.0, 0.02, 0.05])
def test_latency_grows_by_the_force_lag(f_lag):
    unit = default_unit()
    y = simulate(unit, np.tile([0.0, 0.7, -1.7, -1.0, 0.0, 0.0, 0.0], (2, 1)),
                      unit.parameter_vector({"cond_pass_hz": 10.0, "cond_stop_hz": 20.0,
                                             "F_lag": f_lag}))
    sos = online_design(10.0, 20.0)
    _, delay = signal.group_delay(signal.sos2tf(sos), w=[1e-4], fs=FS)
    assert out(unit, y, "latency")[0] == pytest.approx(delay[0] / FS + 8 / FS + f_lag, rel=1e-4)


def test_fading_shows_until_the_command_is_fully_back():
    """200 bad samples: fading from about bad sample 41 (0.205 s > hold_time 0.2 s; the summed
    time decides the boundary step), 160 steps of gain down 0.005 each (fade_time 1 s) to 0.2,
    so 160 steps back up after the spell: bit 8 stays on for them, then clears."""
    unit = default_unit()
    u = inputs(record())[:1400].copy()
    u[400:600, 2] = np.nan
    status = out(unit, unit.simulate(u), "status").astype(int)
    fading = (status & STATUS_FADING) > 0
    assert not fading[:438].any()
    assert fading[442:600].all()
    assert fading[600:755].all()  # good input again, the command still coming back
    assert not fading[765:].any()
    assert not (status[600:] & (STATUS_NONFINITE | STATUS_OUT_OF_RANGE | STATUS_STALE)).any()


@pytest.mark.parametrize(("low", "high", "unstable"), [(5.0, 4.0, True), (4.0, 5.0, False)])
def test_an_unstable_filter_sets_the_internal_bit_from_the_first_step(low, high, unstable):
    """Band-stop edges the wrong way round make an unstable biquad (|a2| > 1): caught from the
    first step, where its state is still small (the FMU refuses such a pair outright)."""
    unit = default_unit()
    u = inputs(record())[:600]
    p = unit.parameter_vector({"bandstop": 1, "bandstop_low_hz": low, "bandstop_high_hz": high})
    internal = (out(unit, unit.simulate(u, p), "status").astype(int) & STATUS_INTERNAL) > 0
    assert internal.all() if unstable else not internal.any()


def test_an_output_beyond_the_growth_limit_sets_the_internal_bit():
    """The selected seat transfer's angle state set to 1e29 rad after 100 steps drives
    alpha_sel = −k_b θ / I_b ≈ −2.5e31 rad/s², beyond the limit: bit 64 exactly while it is
    (it rings down in the 2.5 Hz base mode, ζ = 0.15: about 200 steps a decade), then clear."""
    unit = default_unit()
    u = inputs(record())[:1000]
    p = unit.default_parameters()
    x, c = unit.init(p)
    x, _ = unit.step.mapaccum(100)(x, u[:100].T, p, c)
    x = np.asarray(x.full())[:, -1]
    x[state_layout(4).slices["seat_sel"].start] = GROWTH_LIMIT / 10
    _, y = unit.step.mapaccum(900)(x, u[100:].T, p, c)
    y = np.asarray(y.full()).T
    internal = (out(unit, y, "status").astype(int) & STATUS_INTERNAL) > 0
    grown = np.abs(out(unit, y, "alpha_sel")) > GROWTH_LIMIT
    assert grown[:10].all() and grown.sum() > 100 and not grown[-200:].any()  # it oscillates
    np.testing.assert_array_equal(internal, grown)


# ---------------------------------------------------------------- the command's scale


def test_seat_scale_scales_the_command_and_leaves_the_estimate():
    """The washout is linear, so below the limits the command at ``seat_scale`` s is s times
    the command at 1, on every step; the estimate before the seat chain is untouched."""
    unit = default_unit()
    u = inputs(record())
    full = simulate(unit, u)
    scaled = simulate(unit, u, unit.parameter_vector({"seat_scale": 0.55}))
    assert not (out(unit, full, "status").astype(int) & STATUS_LIMITED).any()
    for name in ("seat_alpha", "seat_omega", "seat_theta"):
        np.testing.assert_allclose(out(unit, scaled, name), 0.55 * out(unit, full, name),
                                   rtol=1e-12, atol=1e-15 * np.max(np.abs(out(unit, full, name))))
    assert np.ptp(out(unit, full, "seat_alpha")) > 0.01
    for name in ("alpha_sel", "alpha_total", "tau[1]", "tau_ex[1]"):
        np.testing.assert_array_equal(out(unit, scaled, name), out(unit, full, name))


def test_seat_scale_keeps_the_limits():
    unit = default_unit()
    y = simulate(unit, imu_ramp(0.3, 12.0), unit.parameter_vector(
        {"source_mode": 1, "washout_hz": 0.0, "seat_scale": 4.0}))
    assert np.max(np.abs(out(unit, y, "seat_omega"))) <= 0.5
    assert np.max(np.abs(out(unit, y, "seat_theta"))) == pytest.approx(0.17)


def test_seat_scale_is_tunable_while_the_fmu_runs():
    """Set in step mode half-way: from that step on the acceleration command is the new
    scale times the unscaled run's, and nothing before it changes."""
    unit = default_unit()
    u = inputs(record())[:1200]
    full = simulate(unit, u)
    slave = open_slave(build(unit)[1])
    start(slave)
    first = run_slave(slave, unit, u[:600])
    slave.fmu.setReal(vrs(unit, ["seat_scale"]), [0.25])
    second = run_slave(slave, unit, u[600:], first=600)
    slave.fmu.terminate()
    slave.fmu.freeInstance()
    alpha = [v.name for v in unit.outputs].index("seat_alpha")
    np.testing.assert_array_equal(first, full[:600])
    np.testing.assert_allclose(second[:, alpha], 0.25 * full[600:, alpha], rtol=1e-12,
                               atol=1e-15)
