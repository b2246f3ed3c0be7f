"""The pendulum form of the base's equation (models/README.md §4.3), against a base integrated
by scipy whose ground, inertia and drive are known, and against the Cramér–Rao bound of a plant
run read by both sensors with the force estimate's noise in the drive."""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np
import pytest
from scipy import integrate

from harness.scenario import load_scenario
from harness.signals import seat_input_columns
from harness.simulation.direct import run_plant, run_seat
from harness.studies.ground_bound import ground_bound
from models.seat import pendulum_form

H = 0.005
INERTIA = 2.0e5
K_B = 2.6e7  # rocking at 1.8 Hz
C_B = 2.0 * 0.12 * np.sqrt(K_B * INERTIA)
REST = 5e3
GRAVITY = 9.81
SECONDS = 16.0
#: The weighting's start (a second of its memory) left out of the fits.
SKIP = 4.0


def drive(t: np.ndarray) -> np.ndarray:
    """A sway at 0.7 and 2.3 Hz and three pulses (N·m)."""
    pulses = sum(np.exp(-0.5 * ((t - t0) / 0.05) ** 2) for t0 in (2.0, 6.5, 11.0))
    return 2e4 * np.sin(2 * np.pi * 0.7 * t) + 8e3 * np.sin(2 * np.pi * 2.3 * t + 1.0) \
        + 3e4 * pulses


def inertia(t, share: float, hz: float):
    """``M₁₁`` swinging by ``share`` at ``hz``, and its first two derivatives."""
    w = 2 * np.pi * hz
    return (INERTIA * (1 + share * np.sin(w * t)), INERTIA * share * w * np.cos(w * t),
            -INERTIA * share * w * w * np.sin(w * t))


@cache
def step_function() -> ca.Function:
    """The form's step as a function of its state, its signals, ``started`` and constants."""
    state = ca.SX.sym("state", pendulum_form.STATE_SIZE)
    signals = ca.SX.sym("signals", 6)
    started = ca.SX.sym("started")
    constant = ca.SX.sym("constant", pendulum_form.CONSTANTS_SIZE)
    equation = pendulum_form.pendulum_equation(
        state, pendulum_form.PendulumSignals(*(signals[i] for i in range(6))), started,
        constant)
    return ca.Function("pendulum_step", [state, signals, started, constant],
                       [equation.tilt, equation.rate, equation.y, equation.state])


def fitted_ground(share: float, hz: float, height: float, inertia_terms: bool = True,
                  sensor_lag: float = 0.0, told_lag: float = 0.0) -> tuple[float, float]:
    """``(k_b, c_b)`` that least squares fits to the weighted form over a record of the base
    ``M₁₁(t) θ̈ + c_b θ̇ + k_b θ + b = −d`` read by a pendulum at ``height`` (``θ − (r_y/g) θ̈``
    exactly, through a first-order low-pass of time constant ``sensor_lag`` integrated with
    the base), the unit told the lag ``told_lag``, from the weighting's first seconds on."""
    t = np.arange(0.0, SECONDS, H)
    lever = height / GRAVITY

    def rates(tt: float, x: np.ndarray) -> list[float]:
        m = inertia(tt, share, hz)[0]
        alpha = (-drive(np.array(tt)) - C_B * x[1] - K_B * x[0] - REST) / m
        pendulum = x[0] - lever * alpha
        sensed = (pendulum - x[2]) / sensor_lag if sensor_lag > 0 else 0.0
        return [x[1], alpha, sensed]

    solution = integrate.solve_ivp(rates, (0.0, t[-1]), [0.0, 0.0, 0.0], t_eval=t,
                                   rtol=1e-11, atol=1e-14, max_step=0.002)
    theta, omega, sensed = solution.y
    m, m_rate, m_accel = inertia(t, share, hz)
    alpha = (-drive(t) - C_B * omega - K_B * theta - REST) / m
    reading = sensed if sensor_lag > 0 else theta - lever * alpha
    on = 1.0 if inertia_terms else 0.0
    constant = pendulum_form.constants({"inclinometer[2]": ca.DM(height),
                                        "gravity": ca.DM(GRAVITY),
                                        "inclinometer_lag": ca.DM(told_lag)}, H)
    constant = ca.Function("constants", [], [constant])()["o0"]
    step = step_function()
    state = np.zeros(pendulum_form.STATE_SIZE)
    rows = []
    for i in range(t.size):
        signals = [reading[i], drive(t[i]), alpha[i], m[i], on * m_rate[i], on * m_accel[i]]
        tilt, rate, y, state = step(state, signals, 1.0 if i else 0.0, constant)
        rows.append([float(tilt), float(rate), float(y)])
    rows = np.array(rows)[round(SKIP / H):]
    columns = np.column_stack([rows[:, 0], rows[:, 1], np.ones(len(rows))])
    k_b, c_b, _ = np.linalg.lstsq(columns, rows[:, 2], rcond=None)[0]
    return k_b, c_b


@pytest.mark.parametrize("height", [1.95, 0.0])
def test_the_form_holds_on_a_base_of_constant_inertia(height):
    """The pendulum at the seat's height (the acceleration thirty times the tilt in its reading
    at the rocking mode) or at the pivot (it reads the tilt alone): the weighted form gives the
    base's ground back to 0.1 %, its derivatives the weighting's own filters."""
    k_b, c_b = fitted_ground(0.0, 0.25, height)
    assert k_b == pytest.approx(K_B, rel=1e-3)
    assert c_b == pytest.approx(C_B, rel=1e-3)


def test_the_inertia_s_change_is_taken_into_the_form():
    """``M₁₁`` swinging by 30 % at 0.5 Hz (a fast move of the arm): with the terms in ``Ṁ₁₁``
    and ``M̈₁₁`` (and the weighting's moment) the ground comes back to 0.5 %; without them
    ``c_b`` errs three times as much as the bound asserted here."""
    k_b, c_b = fitted_ground(0.3, 0.5, 1.95)
    assert k_b == pytest.approx(K_B, rel=5e-3)
    assert c_b == pytest.approx(C_B, rel=5e-3)
    _, c_without = fitted_ground(0.3, 0.5, 1.95, inertia_terms=False)
    assert abs(c_without / C_B - 1.0) > 3 * 5e-3


def test_an_inclinometer_s_own_lag_is_taken_into_the_form_when_told():
    """A pendulum read through a 20 ms first-order low-pass (a MEMS sensor's filter): told the
    lag (``inclinometer_lag``), the form lags the rest of the equation alike and gives the
    ground back to 0.5 % (measured 0.05 %); not told, the reading is 20 ms late against the
    drive, a phase at the rocking mode that the fit can only take as damping: ``c_b`` errs by
    more than a fifth (measured −35 % here, +64 % to +75 % on the plant's runs)."""
    k_b, c_b = fitted_ground(0.0, 0.25, 1.95, sensor_lag=0.02, told_lag=0.02)
    assert k_b == pytest.approx(K_B, rel=5e-3)
    assert c_b == pytest.approx(C_B, rel=5e-3)
    _, c_untold = fitted_ground(0.0, 0.25, 1.95, sensor_lag=0.02)
    assert abs(c_untold / C_B - 1.0) > 0.2


SEEDS = 8


@cache
def stiff_fine_grading(seed: int):
    """fine_grading's plant on a ground twice the file's, with the noise seed ``seed``."""
    scenario = load_scenario("fine_grading")
    machine = scenario.machine
    return run_plant(scenario, overrides={"k_b": 2.0 * machine.base.k_b,
                                          "c_b": 2.0 * machine.base.c_b, "seed": seed})


def test_fine_grading_s_stiff_ground_is_found_near_the_bound_of_both_sensors():
    """The scenario where the base swings least: over eight noise seeds the pendulum form ends
    ``c_b`` within 10 % in at least seven (measured 8; the gyro's form 2: the gyro's own bound
    is 13 %, within 10 % in one draw in two at best), and the spread of ``ln c_b`` is within
    twice the Cramér–Rao bound of an estimator that reads both sensors with the force
    estimate's noise in the drive (measured 4.2 % against 3.7 %), its mean within two of that
    bound (+0.7 %)."""
    machine = load_scenario("fine_grading").machine
    k_b, c_b = 2.0 * machine.base.k_b, 2.0 * machine.base.c_b
    design = {"coupled": 1, "F_lag": 0.01, "cond_pass_hz": 10.0, "cond_stop_hz": 20.0,
              "base_identify": 1}
    errors, gyro_errors = [], []
    for seed in range(1, SEEDS + 1):
        u = stiff_fine_grading(seed).signals[seat_input_columns(machine.n)].to_numpy(float)
        for form, out in ((1, errors), (0, gyro_errors)):
            seat = run_seat(machine, u, design | {"identify_pendulum": form})
            out.append(np.log(seat["c_b_est"].iloc[-1] / c_b))
    errors, gyro_errors = np.array(errors), np.array(gyro_errors)
    bound = ground_bound(stiff_fine_grading(1), k_b, c_b, 2e-3, 1e-4, 250.0)
    assert np.sum(np.abs(np.expm1(errors)) <= 0.1) >= SEEDS - 1
    assert np.sum(np.abs(np.expm1(gyro_errors)) <= 0.1) < np.sum(np.abs(np.expm1(errors)) <= 0.1)
    assert errors.std(ddof=1) <= 2.0 * bound.c_b
    assert abs(errors.mean()) <= 2.0 * bound.c_b


def test_a_plant_s_lagged_inclinometer_is_found_when_the_unit_is_told():
    """paper_cycle's stiff ground with the plant's inclinometer behind a 20 ms first-order
    low-pass of its own (``inclinometer_lag``, on its reading and noise): told the lag, ``c_b``
    ends within 10 % (measured −5.1 %); not told, beyond 30 % (+61 %). The gyro's form, which
    reads the inclinometer only below 0.08 Hz, does not mind (−0.2 % either way)."""
    scenario = load_scenario("paper_cycle")
    machine = scenario.machine
    k_b, c_b = 2.0 * machine.base.k_b, 2.0 * machine.base.c_b
    run = run_plant(scenario, overrides={"k_b": k_b, "c_b": c_b, "inclinometer_lag": 0.02})
    u = run.signals[seat_input_columns(machine.n)].to_numpy(float)
    design = {"coupled": 1, "F_lag": 0.01, "cond_pass_hz": 10.0, "cond_stop_hz": 20.0,
              "base_identify": 1}

    def c_error(settings: dict) -> float:
        return run_seat(machine, u, design | settings)["c_b_est"].iloc[-1] / c_b - 1.0

    assert abs(c_error({"inclinometer_lag": 0.02})) <= 0.1
    assert abs(c_error({})) > 0.3
    assert abs(c_error({"identify_pendulum": 0})) <= 0.1
    assert abs(c_error({"identify_pendulum": 0, "inclinometer_lag": 0.02})) <= 0.1
