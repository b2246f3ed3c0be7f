"""The Cramér–Rao bound of the ground from the gyro, against a second algorithm: the spread of
an efficient estimator over many noise draws.

The record: a base of constant inertia rocking on its ground under a known, swaying and pulsed
torque, integrated by scipy's ``solve_ivp``; the gyro reads its rate with white noise. The
estimator: output-error least squares on the gyro's reading (the model's rate by the bound's
own exact discretisation, :func:`~harness.studies.ground_bound.response_rates`, its initial
state and rest moment solved for at each trial of ``(k_b, c_b)``), which reaches the bound on
a record this long; an error in that discretisation would show as the estimate's bias against
the ``solve_ivp`` record.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, optimize, signal

from harness.scenario import load_scenario
from harness.simulation.direct import run_plant
from harness.studies.ground_bound import (
    FULL_CONTACT,
    Inclinometer,
    bound_from_spells,
    force_lever,
    full_contact_spells,
    ground_bound,
    pendulum_gains,
    pendulum_reading,
    readings,
    response_motion,
    response_rates,
    spectral_information,
    whitened_information,
)
from tests.helpers.kinematics import geometric_model

H = 0.005
INERTIA = 2.0e5
K_B = 2.6e7  # rocking at 1.8 Hz
C_B = 2.0 * 0.12 * np.sqrt(K_B * INERTIA)  # 12 % of critical damping
SIGMA = 2e-3
TRIALS = 60


def drive(t: np.ndarray) -> np.ndarray:
    """A sway at 0.7 and 2.3 Hz and two pulses (N·m)."""
    pulses = sum(np.exp(-0.5 * ((t - t0) / 0.05) ** 2) for t0 in (2.0, 6.5))
    return 2e4 * np.sin(2 * np.pi * 0.7 * t) + 8e3 * np.sin(2 * np.pi * 2.3 * t + 1.0) \
        + 3e4 * pulses


def true_record(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The base's tilt and rate from rest, ``M θ̈ + c θ̇ + k θ = −d``."""
    def rates(tt: float, x: np.ndarray) -> list[float]:
        d = float(np.interp(tt, t, drive(t)))
        return [x[1], (-d - C_B * x[1] - K_B * x[0]) / INERTIA]

    solution = integrate.solve_ivp(rates, (t[0], t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-10,
                                   atol=1e-13, max_step=0.002)
    return solution.y[0], solution.y[1]


def model_rates(k_b: float, c_b: float, d: np.ndarray) -> np.ndarray:
    """Columns, at the record's samples: the rate under ``d`` from rest, the free responses to a
    unit tilt and a unit rate, the response to a unit constant torque; exact for an input
    linear between samples (first-order hold, as the reference integrates it)."""
    n = d.size
    drives = np.column_stack([-d, np.zeros(n), np.zeros(n), np.ones(n)])
    starts = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    return response_rates(np.full(n, INERTIA), c_b, k_b, drives, starts, H)


def estimate(reading: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``(ln k_b, ln c_b)`` minimising the gyro's output error (module docstring)."""
    def residual(p: np.ndarray) -> np.ndarray:
        columns = model_rates(np.exp(p[0]), np.exp(p[1]), d)
        forced, rest = columns[:, 0], columns[:, 1:]
        nuisance, *_ = np.linalg.lstsq(rest, reading - forced, rcond=None)
        return reading - forced - rest @ nuisance

    start = np.log([K_B, C_B])
    return optimize.least_squares(residual, start, x_scale=0.01, diff_step=1e-4).x


def assert_spread_is_the_bound(estimates: np.ndarray, bound, rel: float) -> None:
    """The estimates of ``(ln k_b, ln c_b)`` over the noise draws spread as ``bound`` says, to
    within ``rel``, and are unbiased to within three standard errors."""
    errors = estimates - np.log([K_B, C_B])
    spread = errors.std(axis=0, ddof=1)
    assert spread[0] == pytest.approx(bound.k_b, rel=rel)
    assert spread[1] == pytest.approx(bound.c_b, rel=rel)
    assert np.all(np.abs(errors.mean(axis=0)) <= 3.0 * spread / np.sqrt(len(estimates)))


def test_the_bound_is_the_spread_of_an_efficient_estimate():
    """Over 60 noise draws on an 8 s record the output-error estimate of ``ln k_b`` and
    ``ln c_b`` spreads as the bound says, to within 25 % (the sample's own standard deviation
    is uncertain by about 9 %), and is unbiased to within three of its standard errors."""
    t = np.arange(0.0, 8.0, H)
    theta, omega = true_record(t)
    bound = bound_from_spells([(0, t.size)], np.full(t.size, INERTIA), theta, omega, K_B, C_B,
                              SIGMA, H)
    rng = np.random.default_rng(7)
    d = drive(t)
    estimates = np.array([estimate(omega + SIGMA * rng.standard_normal(t.size), d)
                          for _ in range(TRIALS)])
    assert_spread_is_the_bound(estimates, bound, rel=0.25)
    assert bound.c_b > 2.0 * bound.k_b  # the damping is the harder of the two to tell


PENDULUM = Inclinometer((0.10, 1.95), 1e-4, 9.81)
BOTH_TRIALS = 40


def estimate_from_both(reading: np.ndarray, pendulum: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``(ln k_b, ln c_b)`` minimising both sensors' output errors, each over its own noise:
    the model's motion under ``d`` from a free initial state and rest moment, read by the gyro
    and by a small-angle pendulum, ``θ − (r_y/g) θ̈`` (not the bound's exact partials); the free
    quantities are solved for at each trial of ``(k_b, c_b)``."""
    n = d.size
    drives = np.column_stack([-d, np.zeros(n), np.zeros(n), np.ones(n)])
    starts = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    lever = PENDULUM.point[1] / PENDULUM.gravity
    measured = np.r_[reading / SIGMA, pendulum / PENDULUM.sigma]

    def residual(p: np.ndarray) -> np.ndarray:
        motion = response_motion(np.full(n, INERTIA), np.exp(p[1]), np.exp(p[0]), drives,
                                 starts, H)
        read = motion.positions - lever * motion.accelerations
        columns = np.vstack([motion.rates / SIGMA, read / PENDULUM.sigma])
        forced, free = columns[:, 0], columns[:, 1:]
        nuisance, *_ = np.linalg.lstsq(free, measured - forced, rcond=None)
        return measured - forced - free @ nuisance

    start = np.log([K_B, C_B])
    return optimize.least_squares(residual, start, x_scale=1e-3, diff_step=1e-6).x


def test_the_bound_from_both_sensors_is_the_spread_of_an_efficient_estimate():
    """The same record at a tenth of its size (so the pendulum's reading departs from its
    small-angle form by less than 1e-6 rad), read by the gyro and by a pendulum inclinometer at
    (0.10, 1.95) m with the shipped sensors' noises (2 mrad/s, 0.1 mrad): over 40 noise draws
    the estimate that
    reads both spreads as the bound from both says, to within 30 % (the sample's own standard
    deviation is uncertain by about 11 %), unbiased to within three standard errors; and that
    bound is far below the gyro's alone (the pendulum reads the rocking's acceleration, 30
    times its tilt there, with a noise 50 times smaller as a tilt than the integrated gyro's)."""
    t = np.arange(0.0, 8.0, H)
    theta, omega, d = (x / 10.0 for x in (*true_record(t), drive(t)))  # a linear base
    alpha = (-d - C_B * omega - K_B * theta) / INERTIA
    inertia = np.full(t.size, INERTIA)
    gyro = bound_from_spells([(0, t.size)], inertia, theta, omega, K_B, C_B, SIGMA, H)
    both = bound_from_spells([(0, t.size)], inertia, theta, omega, K_B, C_B, SIGMA, H,
                             PENDULUM, alpha)
    read = pendulum_reading(theta, omega, alpha, PENDULUM)
    rng = np.random.default_rng(17)
    estimates = np.array([
        estimate_from_both(omega + SIGMA * rng.standard_normal(t.size),
                           read + PENDULUM.sigma * rng.standard_normal(t.size), d)
        for _ in range(BOTH_TRIALS)])
    assert_spread_is_the_bound(estimates, both, rel=0.3)
    assert both.c_b < gyro.c_b / 10.0 and both.k_b < gyro.k_b / 10.0


def test_spells_of_full_contact_are_the_long_enough_runs_of_it():
    """A contact record with a 0.4 s spell (too short), a lifted gap and a 1 s spell: only the
    last counts, as the samples it spans."""
    contact = np.r_[np.ones(80), np.full(50, 0.7), np.ones(200), np.full(10, 0.99)]
    assert full_contact_spells(contact, H) == [(130, 330)]


def test_a_plant_run_s_bound_is_that_of_its_truth_on_full_contact():
    """bucket_impact on a ground twice as stiff as its file's: the run's bound is the bound of
    the plant's own pitch and rate over the spells where its tracks press on the ground along
    their whole length, with the pose's inertia about the pivot from the textbook geometric
    Jacobians (not the decomposition's automatic differentiation), to 1e-6; twice the gyro's
    noise doubles it."""
    scenario = load_scenario("bucket_impact")
    machine = scenario.machine
    k_b, c_b = 2.0 * machine.base.k_b, 2.0 * machine.base.c_b
    run = run_plant(scenario, overrides={"k_b": k_b, "c_b": c_b})
    signals = run.signals
    contact = signals["true_track_contact"].to_numpy()
    spells = full_contact_spells(contact, H)
    lifted = contact < FULL_CONTACT
    assert lifted.any() and not any(lifted[a:b].any() for a, b in spells)
    q = signals[[f"true_q{i}" for i in range(1, machine.n + 1)]].to_numpy()
    inertia = np.array([geometric_model(machine, pose)[0][0, 0] for pose in q])
    expected = bound_from_spells(spells, inertia, q[:, 0], signals["true_dq1"].to_numpy(),
                                 k_b, c_b, SIGMA, H)
    got = ground_bound(run, k_b, c_b, SIGMA)
    assert (got.k_b, got.c_b) == pytest.approx((expected.k_b, expected.c_b), rel=1e-6)
    assert got.spells == len(spells) and got.seconds == pytest.approx(sum(
        b - a for a, b in spells) * H)
    noisier = ground_bound(run, k_b, c_b, 2.0 * SIGMA)
    assert (noisier.k_b, noisier.c_b) == pytest.approx((2.0 * got.k_b, 2.0 * got.c_b),
                                                       rel=1e-12)


DRIVE_SIGMA = 1.5e3  # the shipped force estimate's 250 N through a 6 m lever (N·m)


def noise_response(inertia: np.ndarray, gains: np.ndarray, start: int, k_b: float = K_B,
                   c_b: float = C_B) -> np.ndarray:
    """Both sensors' readings (samples × 2) of a base at rest on the ground ``k_b``, ``c_b``
    until a unit error of the drive at sample ``start``, held over its step: by scipy's
    zero-order-hold discretisation of ``M θ̈ + c θ̇ + k θ = −e``, the pendulum reading
    ``g_θ θ + g_ω θ̇ + g_α θ̈`` with the acceleration from that equation (so the error reaches it
    at once)."""
    n = inertia.size
    out = np.zeros((n, 2))
    state = np.zeros(2)
    for i in range(start, n):
        error = 1.0 if i == start else 0.0
        m = inertia[i]
        alpha = (-error - c_b * state[1] - k_b * state[0]) / m
        out[i] = [state[1], gains[i] @ np.r_[state, alpha]]
        a = np.array([[0.0, 1.0], [-k_b / m, -c_b / m]])
        ad, bd, *_ = signal.cont2discrete((a, np.array([[0.0], [1.0 / m]]), np.eye(2),
                                           np.zeros((2, 1))), H, method="zoh")
        state = ad @ state + bd[:, 0] * (-error)
    return out


def sensitivities(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The readings' sensitivities to ``(k_b, c_b)``, the initial state and the rest moment on
    a rocking record (samples × 2 sensors × 5 columns), and the pendulum's gains along it."""
    n = inertia.size
    t = np.arange(n) * H
    d = 2e3 * np.sin(2 * np.pi * 0.7 * t) + 8e2 * np.sin(2 * np.pi * 2.3 * t + 1.0)
    base = response_motion(inertia, C_B, K_B, -d[:, None], np.zeros((2, 1)), H)
    theta, omega, alpha = (x[:, 0] for x in (base.positions, base.rates, base.accelerations))
    gains = pendulum_gains(theta, omega, alpha, PENDULUM)
    drives = np.column_stack([-K_B * (theta - theta[0]), -C_B * omega, np.zeros(n),
                              np.zeros(n), np.ones(n)])
    starts = np.array([[0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0]])
    motion = response_motion(inertia, C_B, K_B, drives, starts, H)
    read = gains[:, :1] * motion.positions + gains[:, 1:2] * motion.rates \
        + gains[:, 2:] * motion.accelerations
    return np.stack([motion.rates, read], axis=1), gains


def test_a_noisy_drive_s_whitening_is_the_inverse_of_the_readings_covariance():
    """The drive known only as the force estimate knows it (white error, 1.5 kN·m per sample,
    growing by half halfway), on a record whose pose changes the inertia by a fifth halfway:
    the Kalman filter's whitened information ``Jᵀ Σ⁻¹ J`` is that of the readings' covariance
    built sample by sample from the noise's responses (scipy's discretisation, the error in the
    pendulum's reading of its own sample) and inverted densely, to 1e-9."""
    n = 300
    inertia = np.where(np.arange(n) < n // 2, INERTIA, 1.2 * INERTIA)
    measured, gains = sensitivities(inertia)
    drive_sigma = np.where(np.arange(n) < n // 2, DRIVE_SIGMA, 1.5 * DRIVE_SIGMA)
    read = readings(inertia, K_B, C_B, SIGMA, PENDULUM, gains)
    got = whitened_information(measured, inertia, K_B, C_B, read, drive_sigma, H)
    responses = np.column_stack([noise_response(inertia, gains, j).ravel() for j in range(n)])
    covariance = (responses * drive_sigma**2) @ responses.T \
        + np.diag(np.tile([SIGMA**2, PENDULUM.sigma**2], n))
    stacked = measured.reshape(2 * n, -1)
    expected = stacked.T @ np.linalg.solve(covariance, stacked)
    assert np.max(np.abs(got - expected)) <= 1e-9 * np.max(np.abs(expected))


def test_the_noise_s_spectral_information_is_the_gaussian_one_of_a_long_record():
    """What the drive's error tells through the spectrum of the base's rocking (Whittle's sum)
    is, on a 6 s record, the exact information ``½ tr(Σ⁻¹ ∂Σ Σ⁻¹ ∂Σ)`` of the readings'
    Gaussian covariance (built from the noise's responses, differentiated numerically) to
    within 15 % for both parameters: the two approach each other as the record grows (at 3 s
    they are 30 % apart for ``k_b``); the exact one is the smaller (its record starts at rest)."""
    n = 1200
    gains_mean = np.array([1.0, 0.0, -PENDULUM.point[1] / PENDULUM.gravity])
    inertia = np.full(n, INERTIA)

    def covariance(k_b: float, c_b: float) -> np.ndarray:
        first = noise_response(inertia, np.tile(gains_mean, (n, 1)), 0, k_b, c_b)
        responses = np.zeros((2 * n, n))
        for j in range(n):
            responses[2 * j:, j] = first[:n - j].ravel()
        return DRIVE_SIGMA**2 * responses @ responses.T \
            + np.diag(np.tile([SIGMA**2, PENDULUM.sigma**2], n))

    step = 1e-4
    density = covariance(K_B, C_B)
    slopes = [(covariance(K_B * np.exp(step), C_B) - covariance(K_B * np.exp(-step), C_B))
              / (2 * step),
              (covariance(K_B, C_B * np.exp(step)) - covariance(K_B, C_B * np.exp(-step)))
              / (2 * step)]
    weighted = [np.linalg.solve(density, slope) for slope in slopes]
    exact = np.array([[0.5 * np.sum(a * b.T) for b in weighted] for a in weighted])
    whittle = spectral_information(n, INERTIA, K_B, C_B, SIGMA, PENDULUM, gains_mean,
                                   DRIVE_SIGMA, H)
    assert np.diag(whittle) == pytest.approx(np.diag(exact), rel=0.15)
    assert np.all(np.diag(exact) < np.diag(whittle))


def test_the_force_s_lever_is_the_bucket_tip_s_reach_from_the_pivot():
    """The driving torque's error per newton of the force estimate's: the length of the bucket
    tip's geometric Jacobian column for joint 1 (``ẑ × (p_tip − p_1)``, the tip's distance
    from the base's pivot), over poses drawn across the joints' ranges, to 1e-9."""
    machine = load_scenario("paper_cycle").machine
    rng = np.random.default_rng(5)
    q = rng.uniform(machine.q_min, machine.q_max, (12, machine.n))
    expected = [np.linalg.norm(geometric_model(machine, pose)[1][:, 0]) for pose in q]
    assert force_lever(machine, q) == pytest.approx(expected, rel=1e-9)
