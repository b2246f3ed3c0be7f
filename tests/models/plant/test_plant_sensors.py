"""The plant's sensors like real ones: a pendulum inclinometer that also sees the base's
acceleration, a pressure-based force estimate with bias, noise and lag, and a plant FMU that
holds its last good input when it is fed NaN or Inf and says so in ``status``."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import signal

from harness.scenario import load_scenario
from harness.simulation.direct import run_plant
from harness.simulation.events import flag_runs
from models.conditioning.offline import nine_point_derivative
from models.machine import load_machine
from models.plant.model import (
    STATUS_INPUT_HELD,
    STATUS_STATE_HELD,
    output_names,
    plant_model,
    plant_state_layout,
)
from tests.helpers.fmu_support import build, open_slave, run_slave, start, vrs

MACHINE = load_machine()
MODEL = plant_model(MACHINE)
NAMES = output_names(MACHINE.n)
COLUMNS = {name: i for i, name in enumerate(NAMES)}


def test_the_inclinometer_reads_tilt_plus_horizontal_acceleration_over_g():
    """Noise-free, the inclinometer's q1 is the angle of the specific force at the seat point
    in the base's frame, with the point's acceleration taken independently, by the nine-point
    stencil applied twice to its position ``R(q1)·r``: to 0.5 % of the reading's departure from
    the tilt (the stencil's own error, measured 0.14 %) away from the 25 ms around the teeth's
    entry into the ground and their exit, where the acceleration steps within a sample. The
    departure (up to 0.16 rad) is ten times the tilt's own range in the dig: a pendulum is no
    pure tilt sensor."""
    scenario = dataclasses.replace(load_scenario("paper_cycle"), duration=12.0)
    s = run_plant(scenario, overrides={"sigma_inclinometer": 0.0}).signals
    q1 = s["true_q1"].to_numpy()
    r = np.array(MACHINE.seat.point)
    x = np.cos(q1) * r[0] - np.sin(q1) * r[1]
    y = np.sin(q1) * r[0] + np.cos(q1) * r[1]
    ax, ay = (nine_point_derivative(nine_point_derivative(v, 0.005), 0.005) for v in (x, y))
    fx, fy = ax, ay + MACHINE.gravity
    reading = np.arctan2(np.cos(q1) * fx + np.sin(q1) * fy, -np.sin(q1) * fx + np.cos(q1) * fy)
    t = s["t"].to_numpy()
    kept = np.ones(t.size, dtype=bool)
    kept[:8] = kept[-8:] = False
    for edge in [e for run in flag_runs(t, s["ground_contact"].to_numpy()) for e in run]:
        kept &= np.abs(t - edge) > 0.025
    departure = s["q1"].to_numpy() - q1
    assert np.abs(departure[kept]).max() > np.ptp(q1)
    error = np.abs(s["q1"].to_numpy() - reading)[kept]
    assert error.max() < 5e-3 * np.abs(departure[kept]).max()


def test_the_force_estimate_has_its_bias_noise_and_lag():
    """At rest with an empty bucket the estimate's error is the bias (300 N, −500 N) plus
    white noise of the set deviation (250 N), uncorrelated from sample to sample; a step of the
    true force (a 500 kg payload set at rest) comes through the 10 ms first-order lag."""
    steps = 4000
    y = MODEL.simulate(np.zeros((steps, MACHINE.n - 1)))
    for axis, bias in (("x", 300.0), ("y", -500.0)):
        error = y[:, COLUMNS[f"F_{axis}"]] - y[:, COLUMNS[f"true_F_{axis}"]]
        assert error.mean() == pytest.approx(bias, abs=4 * 250.0 / math.sqrt(steps))
        assert error.std() == pytest.approx(250.0, rel=0.05)
        assert abs(np.corrcoef(error[1:], error[:-1])[0, 1]) < 0.06
    quiet = {"sigma_force": 0.0, "force_bias_x": 0.0, "force_bias_y": 0.0,
             "payload_init": 500.0}
    p = MODEL.parameter_vector(quiet)
    y = MODEL.simulate(np.zeros((40, MACHINE.n - 1)), p)
    weight = -500.0 * MACHINE.gravity
    np.testing.assert_allclose(y[:, COLUMNS["true_F_y"]], weight, rtol=1e-9)
    np.testing.assert_allclose(y[:, COLUMNS["F_y"]], weight, rtol=1e-9)


def lsim_lagged(x: np.ndarray, t: np.ndarray, lag: float, start: float,
                interp: bool = True) -> np.ndarray:
    """``x`` through ``1/(lag·s + 1)`` from ``start`` at the record's first sample, as scipy's
    ``lsim`` integrates it (``interp``: linear between samples, else held from each one)."""
    system = signal.StateSpace([[-1.0 / lag]], [[1.0 / lag]], [[1.0]], [[0.0]])
    return signal.lsim(system, x, t - t[0], X0=[start], interp=interp)[1]


@pytest.mark.parametrize("lag", [0.01, 0.05])
def test_the_force_estimate_is_the_true_force_through_a_first_order_lag(lag):
    """Noise- and bias-free, the estimate over a dig is the true force through ``1/(T s + 1)``
    as scipy's ``lsim`` integrates it for an input linear between samples, to 1e-12 of the
    force's range (measured 1e-15): as late as its time constant at every frequency. Each
    step's end force held over the step would make it half a step, 2.5 ms, earlier, which here
    is 0.6 to 2.3 % of the range."""
    scenario = dataclasses.replace(load_scenario("paper_cycle"), duration=10.0)
    s = run_plant(scenario, overrides={"force_lag": lag, "sigma_force": 0.0,
                                       "force_bias_x": 0.0, "force_bias_y": 0.0}).signals
    t = s["t"].to_numpy()
    for axis in ("x", "y"):
        estimate, truth = s[f"F_{axis}"].to_numpy(), s[f"true_F_{axis}"].to_numpy()
        expected = lsim_lagged(truth, t, lag, estimate[0])
        span = np.ptp(truth)
        assert span > 1e4  # the dig is in the record
        assert np.abs(estimate - expected).max() < 1e-12 * span
        held = np.abs(estimate - lsim_lagged(np.r_[truth[1:], truth[-1]], t, lag, estimate[0],
                                             interp=False))
        assert held.max() > 5e-3 * span


def test_the_inclinometer_s_own_low_pass_lags_its_reading_and_its_noise():
    """``inclinometer_lag`` (20 ms): the reading over a dig, noise included, is the same seed's
    unlagged reading through ``1/(T s + 1)`` as scipy's ``lsim`` integrates it for an input
    linear between samples, to 1e-12 of the reading's range (measured 1e-16); the encoders, the
    force estimate and the IMU are untouched, bit for bit. The default is no lag."""
    assert next(v for v in MODEL.parameters if v.name == "inclinometer_lag").start == 0.0
    scenario = dataclasses.replace(load_scenario("paper_cycle"), duration=10.0)
    plain = run_plant(scenario).signals
    lagged = run_plant(scenario, overrides={"inclinometer_lag": 0.02}).signals
    reading = plain["q1"].to_numpy()
    expected = lsim_lagged(reading, plain["t"].to_numpy(), 0.02, lagged["q1"].iloc[0])
    span = np.ptp(reading)
    assert np.abs(lagged["q1"].to_numpy() - expected).max() < 1e-12 * span
    assert np.abs(lagged["q1"].to_numpy() - reading).max() > 0.05 * span
    untouched = NAMES[1:MACHINE.n + 3]
    np.testing.assert_array_equal(lagged[untouched].to_numpy(), plain[untouched].to_numpy())


def test_the_plant_fmu_lags_its_inclinometer_as_the_python_reference_does():
    """Through fmpy, ExcavatorPlant.fmu with ``inclinometer_lag`` 20 ms and ``force_lag`` 30 ms
    on a second of smooth commands: every output equals the Python reference with the same
    parameters to 1e-12, and the lagged reading differs from the unlagged one (the parameter
    reaches the generated C)."""
    t = np.arange(200) * 0.005
    u = 0.05 * np.column_stack([np.sin(2 * np.pi * t), np.cos(3 * t), -np.sin(5 * t)])
    lags = {"inclinometer_lag": 0.02, "force_lag": 0.03}
    slave = open_slave(build(MODEL)[1], "plant-lags")
    start(slave, dict(zip(vrs(MODEL, lags), lags.values(), strict=True)))
    try:
        y = run_slave(slave, MODEL, u)
    finally:
        slave.fmu.terminate()
        slave.fmu.freeInstance()
    reference = MODEL.simulate(u, MODEL.parameter_vector(lags))
    scale = np.maximum(1.0, np.abs(reference).max(axis=0))
    assert (np.abs(y - reference) <= 1e-12 * scale).all()
    unlagged = MODEL.simulate(u)[:, COLUMNS["q1"]]
    assert np.abs(y[:, COLUMNS["q1"]] - unlagged).max() > 1e-5


def test_a_force_estimate_without_lag_is_the_true_force_plus_bias_and_noise():
    """``force_lag = 0`` (a load cell at the tip, or a scenario that wants no lag): the noise-
    and bias-free estimate equals the true force on every step of a dig, bit for bit, in the
    Python reference and in the FMU."""
    scenario = dataclasses.replace(load_scenario("paper_cycle"), duration=10.0)
    s = run_plant(scenario, overrides={"force_lag": 0.0, "sigma_force": 0.0,
                                       "force_bias_x": 0.0, "force_bias_y": 0.0}).signals
    for axis in ("x", "y"):
        np.testing.assert_array_equal(s[f"F_{axis}"], s[f"true_F_{axis}"])
    assert np.ptp(s["true_F_x"]) > 1e4  # the dig is in the record
    quiet = {"force_lag": 0.0, "sigma_force": 0.0, "force_bias_x": 0.0, "force_bias_y": 0.0,
             "payload_init": 500.0}
    slave = open_slave(build(MODEL)[1])
    start(slave, dict(zip(vrs(MODEL, quiet), quiet.values(), strict=True)))
    y = run_slave(slave, MODEL, np.zeros((40, MACHINE.n - 1)))
    slave.fmu.terminate()
    slave.fmu.freeInstance()
    assert np.isfinite(y).all()
    np.testing.assert_array_equal(y[:, COLUMNS["F_y"]], y[:, COLUMNS["true_F_y"]])


def _nan_inputs() -> np.ndarray:
    """A second of smooth commands with NaN, +Inf and −Inf on single channels and steps."""
    t = np.arange(200) * 0.005
    u = 0.05 * np.column_stack([np.sin(2 * np.pi * t), np.cos(3 * t), -np.sin(5 * t)])
    u[50, 0] = np.nan
    u[51:54, 1] = np.inf
    u[120, 2] = -np.inf
    u[150, :] = np.nan
    return u


def _held(u: np.ndarray) -> np.ndarray:
    """The inputs with each non-finite entry replaced by the channel's last finite one."""
    out = u.copy()
    for j in range(out.shape[1]):
        for k in range(out.shape[0]):
            if not np.isfinite(out[k, j]):
                out[k, j] = out[k - 1, j] if k else 0.0
    return out


def test_a_non_finite_input_is_held_and_flagged_in_the_python_reference():
    """Every output stays finite; a NaN or Inf input step gives exactly the outputs of the
    last good input held (by hand), and ``status`` flags exactly those steps."""
    u = _nan_inputs()
    y = MODEL.simulate(u)
    assert np.isfinite(y).all()
    status = y[:, COLUMNS["status"]]
    bad = ~np.isfinite(u).all(axis=1)
    np.testing.assert_array_equal(status, np.where(bad, STATUS_INPUT_HELD, 0))
    repaired = MODEL.simulate(_held(u))
    np.testing.assert_array_equal(np.delete(y, COLUMNS["status"], axis=1),
                                  np.delete(repaired, COLUMNS["status"], axis=1))


def test_the_plant_fmu_holds_a_non_finite_input_and_says_so():
    """Through fmpy, the built ExcavatorPlant.fmu fed the same NaN/Inf record: doStep is OK,
    no output is ever non-finite, ``status`` is 1 exactly on the bad steps, and every output
    equals the Python reference to 1e-12."""
    _, unzipped = build(MODEL)
    slave = open_slave(unzipped, "plant-nan")
    start(slave)
    try:
        u = _nan_inputs()
        y = run_slave(slave, MODEL, u)
    finally:
        slave.fmu.terminate()
        slave.fmu.freeInstance()
    assert np.isfinite(y).all()
    bad = ~np.isfinite(u).all(axis=1)
    np.testing.assert_array_equal(y[:, COLUMNS["status"]], np.where(bad, STATUS_INPUT_HELD, 0))
    reference = MODEL.simulate(u)
    scale = np.maximum(1.0, np.abs(reference).max(axis=0))
    assert (np.abs(y - reference) <= 1e-12 * scale).all()


def test_a_soil_without_resistance_cut_speed_or_density_is_no_soil_above_the_ground():
    """0 is in the declared ranges of the soil's penetration resistance, cutting-speed
    regularisation and density: with the bucket above the ground every soil term is exactly
    zero, so the run at rest equals the default soil's bit for bit (no 0/0 at a tip at rest)."""
    u = np.zeros((100, MACHINE.n - 1))
    reference = MODEL.simulate(u)
    assert (reference[:, COLUMNS["true_depth"]] < 0.0).all()
    for field in ("cut_speed", "bearing", "density"):
        y = MODEL.simulate(u, MODEL.parameter_vector({f"soil_{field}": 0.0}))
        np.testing.assert_array_equal(y, reference, err_msg=field)


def test_parameters_the_fixed_step_cannot_resolve_hold_the_state_and_say_so():
    """A valve lag of 0.1 ms (within its declared range) is below what RK4 on 0.5 ms sub-steps
    resolves (its stability ends near 0.18 ms): the integration leaves the finite range, the
    plant keeps the state it started the step from, ``status`` says so (bit 2), and no output
    is ever non-finite; the machine file's lag on the same command never sets the bit."""
    u = np.tile([-0.15, -0.4, 0.0], (400, 1))
    assert (MODEL.simulate(u)[:, COLUMNS["status"]] == 0).all()
    y = MODEL.simulate(u, MODEL.parameter_vector({"valve_lag[2]": 1e-4}))
    assert np.isfinite(y).all()
    held = (y[:, COLUMNS["status"]].astype(int) & STATUS_STATE_HELD) != 0
    assert held.sum() > 100
    states = [COLUMNS[f"true_q{i}"] for i in range(1, MACHINE.n + 1)]
    rows = np.flatnonzero(held[1:]) + 1
    np.testing.assert_array_equal(y[rows][:, states], y[rows - 1][:, states])


#: An arm of 3e8 kg (its declared range reaches 1e9 kg): the first step ends in a state within
#: the finite range whose outputs are not (measured: the second step's integration reaches
#: q ≈ 1e80 rad and q̇ ≈ 1e180 rad/s, where the mass matrix's solve gives NaN).
HEAVY_ARM = {"m[3]": 296420508.70899534}
#: The outputs that are functions of the state and the parameters alone (no noise, no lag).
TRUTH = [COLUMNS[name] for name in NAMES if name.startswith("true_")]


def test_a_step_whose_outputs_would_not_be_finite_holds_the_state_and_says_so():
    """With the heavy arm and the valves closed, the first step is an ordinary one (status 0);
    every later one would end where the outputs are not finite, so the plant keeps the state
    after the first step (status bit 2) and reports that state's outputs: the truth is row 0's,
    bit for bit, and no output is ever non-finite."""
    steps = 20
    y = MODEL.simulate(np.zeros((steps, MACHINE.n - 1)), MODEL.parameter_vector(HEAVY_ARM))
    assert np.isfinite(y).all()
    np.testing.assert_array_equal(y[:, COLUMNS["status"]],
                                  [0] + [STATUS_STATE_HELD] * (steps - 1))
    np.testing.assert_array_equal(y[1:, TRUTH], np.tile(y[0, TRUTH], (steps - 1, 1)))


def test_the_plant_fmu_holds_the_state_when_its_outputs_would_not_be_finite():
    """The heavy arm through the built ExcavatorPlant.fmu (fmpy, FMI 2.0): every output finite,
    ``status`` 0 then 2, and every output equal to the Python reference to 1e-12."""
    _, unzipped = build(MODEL)
    slave = open_slave(unzipped, "plant-heavy-arm")
    start(slave, dict(zip(vrs(MODEL, HEAVY_ARM), HEAVY_ARM.values(), strict=True)))
    u = np.zeros((20, MACHINE.n - 1))
    try:
        y = run_slave(slave, MODEL, u)
    finally:
        slave.fmu.terminate()
        slave.fmu.freeInstance()
    assert np.isfinite(y).all()
    np.testing.assert_array_equal(y[:, COLUMNS["status"]], [0] + [STATUS_STATE_HELD] * 19)
    reference = MODEL.simulate(u, MODEL.parameter_vector(HEAVY_ARM))
    scale = np.maximum(1.0, np.abs(reference).max(axis=0))
    assert (np.abs(y - reference) <= 1e-12 * scale).all()


def test_outputs_that_even_the_held_state_cannot_give_read_zero():
    """A start state nobody checked that is not finite (a restored state with the boom's angle
    NaN) is held as it is (status bit 2), with the force lag it started from; the outputs that
    need the boom's angle (its encoder and truth, the accelerations, the forces and the depth)
    read 0, and the others are the state's own: the other angles and rates, and each oil
    column's torque ``τ_r·sat(k·s/τ_r)`` by hand (valves and joints at rest)."""
    layout = plant_state_layout(MACHINE.n)
    p = MODEL.default_parameters()
    x0, c = MODEL.init(p)
    x = np.asarray(x0).ravel()
    x[layout.slices["q"].start + 1] = np.nan
    x_next, y = (np.asarray(v).ravel() for v in MODEL.step(x, np.zeros(MACHINE.n - 1), p, c))
    np.testing.assert_array_equal(x_next[: layout.slices["held"].start],
                                  x[: layout.slices["held"].start])
    assert np.isfinite(y).all()
    assert y[COLUMNS["status"]] == STATUS_STATE_HELD
    zero = ["q2", "true_q2", "F_x", "F_y", "true_F_x", "true_F_y", "true_depth"]
    zero += [f"true_ddq{k}" for k in range(1, MACHINE.n + 1)]
    np.testing.assert_array_equal(y[[COLUMNS[name] for name in zero]], 0.0)
    q, dq = x[layout.slices["q"]], x[layout.slices["dq"]]
    for k in (1, 3, 4):
        assert y[COLUMNS[f"true_q{k}"]] == q[k - 1]
    np.testing.assert_array_equal(y[[COLUMNS[f"true_dq{k}"] for k in range(1, 5)]], dq)
    hydraulics = MACHINE.hydraulics
    for j in range(2, MACHINE.n + 1):
        k, relief = hydraulics.stiffness[j - 2], hydraulics.relief_torque[j - 2]
        ratio = k * x[layout.slices["s"]][j - 2] / relief
        torque = relief * ratio / (1.0 + ratio**8) ** 0.125
        assert y[COLUMNS[f"true_tau{j}"]] == pytest.approx(torque, rel=1e-12)
