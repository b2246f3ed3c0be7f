"""The seat IMU's rate noise, as the ground's identification sees it (models/README.md §4.3).

The gyro's white noise ``n`` (variance ``σ²`` per sample) reaches the three band-passed signals
of the base's equation by one linear path each, all behind the same conditioning (the force-lag
alignment ``L`` and the low-pass ``C``, run on the rate before it branches) and the same delay to
the common time base, and all through the identification's band ``B`` (high-pass, low-pass):

- the rate ``ω``: itself, ``Q_ω = 1``;
- its derivative ``α`` (the nine-point stencil, centred on the time base):
  ``Q_α = D(Ω) = (2j/h) Σ_m c_m sin(mΩ)``, purely imaginary;
- the pitch ``θ``: the complementary blend of the integrated rate and the pendulum's tilt,
  whose correction carries ``(r_y/g) α`` of the rate's noise,
  ``Q_θ = ((1 − s)(h/2)(1 + z⁻¹) + s (r_y/g) D) / (1 − (1 − s) z⁻¹)``, ``s = h/τ``,
  ``z = e^{jΩ}``.

So the noise's covariances in the band are ``σ² g_ab`` with

    g_ab = (1/π) ∫₀^π |L C B|² Re(Q_a Q_b*) dΩ

(``g_ωα = 0``: ``Q_α`` is imaginary). The magnitudes are the bilinear Butterworth's closed forms
``1 / (1 + (ω_a/ω_c)^{2N})`` at the analog frequency ``ω_a = 2 f_s tan(Ω/2)``; the integral runs
on :data:`GRID_POINTS` log-spaced frequencies by Simpson's rule in ``ln Ω`` (nine intervals per
decade: within 0.2 % of a fine integral).

``σ²`` itself is measured while the unit runs: the rate's second difference between fresh
consecutive samples, ``n_k − 2 n_{k−1} + n_{k−2}``, has variance ``6 σ²``, while the base's own
motion (below 10 Hz) leaves less than a thousandth of it there at 200 Hz. A master whose
communication step spans ``m`` internal steps holds each sample ``m`` steps: in the band that
is white noise of ``m σ²`` per internal step, which is the variance kept.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from models.conditioning.stencil import NINE_POINT, STENCIL_DELAY

#: Frequencies of the noise integral (log-spaced from :data:`GRID_LOW_HZ` to just below
#: Nyquist).
GRID_POINTS = 41
GRID_LOW_HZ = 0.005
#: Averaging time of the measured noise variance (s); shorter records average all they have.
VARIANCE_TIME = 10.0
#: The second difference's variance over the white noise's.
SECOND_DIFFERENCE_GAIN = 6.0
#: Once :data:`SPIKE_WARMUP` samples (0.1 s) are in, a sample counts at most this many times
#: the variance so far (a glitch of the sensor, five standard deviations of its second
#: difference; white noise goes beyond it once in a million samples).
SPIKE_LIMIT = 25.0
SPIKE_WARMUP = 20
#: The least second difference of the rate (rad/s) that counts as a glitch, whatever the
#: measured noise: above any the machine's own motion gives in the shipped scenarios (at most
#: 0.006 rad/s), below the shipped sensor's noise limit (0.025 rad/s).
GLITCH_FLOOR = 0.01


def frequency_grid(h: float) -> np.ndarray:
    """The integral's digital frequencies Ω (rad/sample), log-spaced, ending at 0.98 π."""
    nyquist = 0.5 / h
    return 2.0 * np.pi * h * np.geomspace(GRID_LOW_HZ, 0.98 * nyquist, GRID_POINTS)


def stencil_response(Omega: np.ndarray, h: float) -> np.ndarray:
    """``D(Ω) / j``: the centred nine-point stencil's (real) frequency response, rad/s per
    rad."""
    centred = NINE_POINT[STENCIL_DELAY + 1:]
    return (2.0 / h) * sum(c * np.sin((m + 1) * Omega) for m, c in enumerate(centred))


def _power_lowpass(analog, corner, order):
    """``1 / (1 + (ω_a/ω_c)^{2N})``."""
    return 1.0 / (1.0 + (analog / corner) ** (2.0 * order))


def band_power(lowpass_order, lowpass_corner, f_lag, highpass_corner, band_lowpass_corner,
               h: float) -> list[tuple]:
    """The noise integral's grid: for each frequency ``(ω_a, D/j, cos Ω, −sin Ω, w)``, ``w``
    the Simpson weight (over π) times the conditioning's and the band's power response
    ``|L C B|²`` there. Corners are analog (rad/s, pre-warped as the filters place them);
    ``f_lag`` 0 is no lag."""
    Omega = frequency_grid(h)
    analog = 2.0 / h * np.tan(Omega / 2.0)
    d = stencil_response(Omega, h)
    step = np.log(Omega[1] / Omega[0])
    simpson = np.ones(GRID_POINTS)
    simpson[1:-1:2], simpson[2:-1:2] = 4.0, 2.0
    weight = simpson * step / 3.0 * Omega
    grid = []
    for a_w, d_w, z_re, z_im, dw in zip(analog, d, np.cos(Omega), -np.sin(Omega), weight,
                                        strict=True):
        passband = _power_lowpass(a_w, lowpass_corner, lowpass_order)
        lag = 1.0 / (1.0 + (a_w * f_lag) ** 2)
        high = 1.0 - _power_lowpass(a_w, highpass_corner, 2)
        low = _power_lowpass(a_w, band_lowpass_corner, 2)
        grid.append((a_w, d_w, z_re, z_im, passband * lag * high * low * dw / np.pi))
    return grid


def noise_gains(lowpass_order, lowpass_corner, f_lag, highpass_corner, band_lowpass_corner,
                blend_time, r_y, gravity, h: float) -> ca.SX:
    """``(g_θθ, g_θω, g_ωω, g_θα)`` of the module docstring: the band-passed pitch's, rate's and
    acceleration's noise covariances per unit noise variance (the corners as
    :func:`band_power`'s)."""
    s = h / blend_time
    g = [0.0, 0.0, 0.0, 0.0]
    for _, d_w, z_re, z_im, W in band_power(lowpass_order, lowpass_corner, f_lag,
                                            highpass_corner, band_lowpass_corner, h):
        # Q_θ = (A + j E) / (1 − (1 − s) z⁻¹) with z⁻¹ = z_re + j z_im
        num_re = (1.0 - s) * 0.5 * h * (1.0 + z_re)
        num_im = (1.0 - s) * 0.5 * h * z_im + s * r_y / gravity * d_w
        den_re = 1.0 - (1.0 - s) * z_re
        den_im = -(1.0 - s) * z_im
        den2 = den_re**2 + den_im**2
        q_re = (num_re * den_re + num_im * den_im) / den2
        q_im = (num_im * den_re - num_re * den_im) / den2
        g[0] = g[0] + W * (q_re**2 + q_im**2)
        g[1] = g[1] + W * q_re
        g[2] = g[2] + W
        g[3] = g[3] + W * d_w * q_im
    return ca.vertcat(*g)


def is_glitch(second, variance, count, spacing):
    """1 when, once :data:`SPIKE_WARMUP` samples are in, the squared second difference ``second``
    of the raw rate over three new samples exceeds :data:`SPIKE_LIMIT` times the measured
    white noise's (``variance / spacing``, the measured variance without the hold's scaling)
    and :data:`GLITCH_FLOOR` squared: a glitch of the sensor. The machine's own motion stays
    below a fifteenth of the noise's limit in every shipped scenario, on grounds 0.5 to 3
    times the file's and on machines of 6 t and 20 t."""
    limit = ca.fmax(SPIKE_LIMIT * SECOND_DIFFERENCE_GAIN * variance / spacing, GLITCH_FLOOR**2)
    return ca.logic_and(count >= SPIKE_WARMUP, second**2 > limit)


def second_difference(sample, kept: ca.SX):
    """``sample`` less twice the newer of the two ``kept`` new samples plus the older."""
    return sample - 2.0 * kept[0] + kept[1]


def updated_variance(variance, count, second, usable, spacing, h: float):
    """The measured noise variance and its sample count after this sample: the second difference
    ``second`` of the raw rate over this and the two new samples before joins the running
    mean when ``usable`` (the three consecutive, new and good). A master that steps
    ``spacing`` internal steps at a time holds each sample that long, which puts ``spacing``
    times the noise's power into the band (well below its rate): the variance kept is the
    one of white noise per internal step with that power, ``spacing · σ²``. A glitch counts
    at most :data:`SPIKE_LIMIT` times the variance so far."""
    weight = ca.fmax(spacing * h / VARIANCE_TIME, 1.0 / (count + 1.0))
    sample = spacing * second**2 / SECOND_DIFFERENCE_GAIN
    sample = ca.if_else(count >= SPIKE_WARMUP, ca.fmin(sample, SPIKE_LIMIT * variance), sample)
    estimate = variance + weight * (sample - variance)
    finite = ca.fabs(estimate) <= 1e300
    take = ca.logic_and(usable, finite)
    return ca.if_else(take, estimate, variance), ca.if_else(take, count + 1.0, count)
