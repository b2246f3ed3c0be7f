"""The IMU rate noise and the inclinometer's as the ground's identification sees them, and the
least squares' correction for the IMU's (models/seat/imu_noise.py, models/seat/pendulum_form.py,
models/seat/identification.py)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy import signal

from models.conditioning.sizing import PASS_RIPPLE_DB, STOP_ATTENUATION_DB
from models.conditioning.stencil import NINE_POINT
from models.seat.identification import NOISE_SHARE_MAX, noise_corrected
from models.seat.imu_noise import noise_gains, updated_variance
from models.seat.pendulum_form import reading_noise_gains

H = 0.005
FS = 1.0 / H
GRAVITY, R_Y, BLEND = 9.81, 1.95, 2.0


def _prewarped(hz: float) -> float:
    return 2.0 * FS * np.tan(np.pi * hz / FS)


def _conditioned_impulse(pass_hz: float, stop_hz: float, f_lag: float, steps: int) -> np.ndarray:
    """A unit impulse through the lag and the low-pass that ``buttord`` sizes (scipy's
    designs), ``steps`` samples."""
    x = np.zeros(steps)
    x[0] = 1.0
    if f_lag > 0:
        x = signal.lfilter(*signal.bilinear([1.0], [f_lag, 1.0], FS), x)
    order, corner = signal.buttord(pass_hz, stop_hz, PASS_RIPPLE_DB, STOP_ATTENUATION_DB,
                                   fs=FS)
    return signal.sosfilt(signal.butter(order, corner, output="sos", fs=FS), x)


def _impulse_gains(pass_hz: float, stop_hz: float, f_lag: float, band: tuple[float, float]):
    """``(g_θθ, g_θω, g_ωω, g_θα)`` as sums of products of impulse responses, each path built
    sample by sample from scipy's filter designs: the lag, the low-pass that ``buttord`` sizes,
    the nine-point stencil, the complementary blend and the band's two Butterworths."""
    steps = round(60.0 / H)
    x = _conditioned_impulse(pass_hz, stop_hz, f_lag, steps)
    omega = np.concatenate([np.zeros(8), x])[:steps]
    alpha = np.concatenate([np.zeros(4), np.convolve(x, NINE_POINT[::-1])[:steps] / H])[:steps]
    s = H / BLEND
    theta = np.zeros(steps)
    for k in range(1, steps):
        theta[k] = (1 - s) * (theta[k - 1] + 0.5 * H * (omega[k - 1] + omega[k])) \
            + s * R_Y / GRAVITY * alpha[k]
    high = signal.butter(2, band[0], "high", output="sos", fs=FS)
    low = signal.butter(2, band[1], output="sos", fs=FS)
    t, w, a = (signal.sosfilt(low, signal.sosfilt(high, v)) for v in (theta, omega, alpha))
    return np.array([t @ t, t @ w, w @ w, t @ a]), w @ a


@pytest.mark.parametrize(("pass_hz", "stop_hz", "f_lag", "band"), [
    (10.0, 20.0, 0.01, (0.5, 3.0)),   # the shipped coupled design's
    (1.0, 3.0, 0.0, (0.5, 3.0)),      # the study's conditioning cuts into the band
    (10.0, 20.0, 0.05, (0.2, 5.0)),
])
def test_noise_gains_are_the_sums_of_the_paths_impulse_responses(pass_hz, stop_hz, f_lag, band):
    order, corner = signal.buttord(pass_hz, stop_hz, PASS_RIPPLE_DB, STOP_ATTENUATION_DB, fs=FS)
    gains = np.array(noise_gains(float(order), _prewarped(corner), f_lag, _prewarped(band[0]),
                                 _prewarped(band[1]), BLEND, R_Y, GRAVITY, H)).ravel()
    expected, rate_acceleration = _impulse_gains(pass_hz, stop_hz, f_lag, band)
    assert gains == pytest.approx(expected, rel=0.005)
    # the rate and its centred derivative are uncorrelated, the pitch and the acceleration
    # anti-correlated as an integral and a derivative are (E[θ α] = −E[ω²] for θ' = ω)
    assert abs(rate_acceleration) <= 1e-3 * np.sqrt(expected[2] * np.sum(expected[2]))
    assert expected[3] < 0


def _reading_impulse_gains(pass_hz: float, stop_hz: float, f_lag: float,
                           band: tuple[float, float], r: float) -> np.ndarray:
    """``(g_pp, g_ṗṗ)`` as sums of squares of impulse responses built from scipy's designs: the
    lag, the low-pass that ``buttord`` sizes, the pendulum form's weighting ``1/(1 + r s)²`` and
    ``s/(1 + r s)²`` (bilinear) and the band's two Butterworths."""
    steps = round(60.0 / H)
    x = _conditioned_impulse(pass_hz, stop_hz, f_lag, steps)
    weighting = [r * r, 2.0 * r, 1.0]
    tilt = signal.lfilter(*signal.bilinear([1.0], weighting, FS), x)
    rate = signal.lfilter(*signal.bilinear([1.0, 0.0], weighting, FS), x)
    high = signal.butter(2, band[0], "high", output="sos", fs=FS)
    low = signal.butter(2, band[1], output="sos", fs=FS)
    p, q = (signal.sosfilt(low, signal.sosfilt(high, v)) for v in (tilt, rate))
    return np.array([p @ p, q @ q])


@pytest.mark.parametrize(("pass_hz", "stop_hz", "f_lag", "band", "weight_hz"), [
    (10.0, 20.0, 0.01, (0.5, 3.0), 0.7),   # the shipped coupled design's
    (1.0, 3.0, 0.0, (0.5, 3.0), 0.7),      # the study's conditioning cuts into the band
    (10.0, 20.0, 0.05, (0.2, 5.0), 2.0),
])
def test_reading_noise_gains_are_the_sums_of_the_form_s_impulse_responses(
        pass_hz, stop_hz, f_lag, band, weight_hz):
    order, corner = signal.buttord(pass_hz, stop_hz, PASS_RIPPLE_DB, STOP_ATTENUATION_DB, fs=FS)
    r = 1.0 / (2.0 * np.pi * weight_hz)
    gains = np.array(reading_noise_gains(float(order), _prewarped(corner), f_lag,
                                         _prewarped(band[0]), _prewarped(band[1]), r, H)).ravel()
    assert gains == pytest.approx(_reading_impulse_gains(pass_hz, stop_hz, f_lag, band, r),
                                  rel=0.005)


@pytest.mark.parametrize("glitch", [False, True])
def test_measured_noise_variance_is_the_white_noises_under_the_bases_motion(glitch):
    """Under a strong 2 Hz and 7 Hz motion, with a spell of bad input left out, and with a
    single 0.5 rad/s glitch 5 s before the end (within the rate's range: a good sample), whose
    three second differences, unlimited, would raise the estimate 31-fold for seconds."""
    rng = np.random.default_rng(3)
    t = np.arange(round(60.0 / H)) * H
    sigma = 0.002
    rate = 0.05 * np.sin(2 * np.pi * 2.0 * t) + 0.02 * np.sin(2 * np.pi * 7.0 * t) \
        + sigma * rng.standard_normal(t.size)
    if glitch:
        rate[t.size - round(5.0 / H)] += 0.5
    v, n, r, p, b, u = (ca.SX.sym(name) for name in "vnrpbu")
    step = ca.Function("step", [v, n, r, p, b, u],
                       list(updated_variance(v, n, r - 2.0 * p + b, u, 1.0, H)))
    variance, count = 0.0, 0.0
    for k in range(2, t.size):
        usable = 0.0 if 3000 <= k < 4000 else 1.0  # a spell of bad input is left out
        variance, count = (float(x) for x in step(variance, count, rate[k], rate[k - 1],
                                                  rate[k - 2], usable))
    assert count == t.size - 2 - 1000
    # a 10 s running mean of 2000 squared second differences: a few per cent
    assert variance == pytest.approx(sigma**2, rel=0.08)


def _corrected(theta_ls, cov, info, bounds=(0.01, 100.0, 0.01, 100.0)) -> np.ndarray:
    return np.array(noise_corrected(ca.DM(theta_ls), ca.DM(cov), ca.DM(info),
                                    ca.DM(bounds))).ravel()


def test_noise_correction_solves_the_bias_compensated_normal_equations():
    """Errors in the regressors of known covariance: the corrected estimate from the
    recursion's ``ϑ`` and ``P`` is the solution of ``(Π + R − N_φφ) ϑ = Π ϑ₀ + r − N_φy``,
    and recovers the true parameters that plain least squares underestimates."""
    rng = np.random.default_rng(11)
    samples, true = 20000, np.array([1.8, 2.2])
    phi = rng.standard_normal((samples, 2)) @ np.array([[1.0, 0.3], [0.0, 0.5]])
    y = phi @ true
    noise = np.array([[0.09, 0.01], [0.01, 0.04]])
    noise_y = np.array([0.02, 0.0])                    # y's noise correlated with θ's
    errors = rng.multivariate_normal(np.zeros(3), np.block([
        [noise, noise_y[:, None]], [noise_y[None, :], np.array([[0.05]])]]), samples)
    phi_m, y_m = phi + errors[:, :2], y + errors[:, 2]
    prior, theta0 = np.eye(2), np.array([1.0, 1.0])
    R, r = phi_m.T @ phi_m, phi_m.T @ y_m
    cov = np.linalg.inv(prior + R)
    theta_ls = cov @ (prior @ theta0 + r)
    N = samples * noise
    info = [N[0, 0], N[0, 1], N[1, 1], samples * noise_y[0]]
    expected = np.linalg.solve(prior + R - N, prior @ theta0 + r - samples * noise_y)
    assert _corrected(theta_ls, cov, info) == pytest.approx(expected, rel=1e-9)
    assert expected == pytest.approx(true, rel=0.02)
    assert np.all(theta_ls < 0.96 * true)             # least squares' pull toward zero


def test_noise_correction_is_capped_where_the_band_holds_more_noise_than_motion():
    cov = np.diag([0.5, 0.25])
    info = [3.0, 0.0, 1.0, 0.0]                        # P N = diag(1.5, 0.25): share 1.5
    scale = NOISE_SHARE_MAX / 1.5
    theta = _corrected([0.4, 0.6], cov, info)
    assert theta == pytest.approx([0.4 / (1 - scale * 1.5), 0.6 / (1 - scale * 0.25)])
    # and bounded as the estimate is
    assert _corrected([0.4, 0.6], cov, info, (0.1, 0.5, 0.1, 0.62)) \
        == pytest.approx([0.5, 0.62])
