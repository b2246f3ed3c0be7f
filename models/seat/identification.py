"""Online identification of the ground under the tracks: ``k_b``, ``c_b`` (models/README.md §4).

The base's own equation, with the seat's pitch ``θ`` (the inclinometer's tilt blended with the
integrated IMU rate, :mod:`models.seat.base_pitch`), its rate ``ω`` from the IMU and its
acceleration ``α`` from the IMU's derivative, all on the identification's own signal path (its
low-pass ``identify_cond_pass_hz``/``identify_cond_stop_hz``, independent of the seat command's
conditioning, :func:`models.seat_filter.signal_path`), is linear in both unknowns while the
whole track length presses on the ground:

    y := −d − M_11 α = k_b θ + c_b ω + b

with ``d`` the model's driving torque (all sources) and ``b`` the spring's rest moment
(``−k_b q_1,rest``) and whatever constant the sensors add (the gyro's bias through the blend).
``d + M_11 α`` is the model's ground moment ``tau[1]``; where an edge of the tracks has lifted,
``y`` is minus the moment of the linear law that gives it, through the inverse of the tracks'
one-sided law (:func:`models.seat.coupled.linear_ground_moment`; inside the kern it is
``tau[1]`` itself), and the equation holds again.
The same band-pass — a 2nd-order Butterworth high-pass at ``identify_highpass_hz`` then a
2nd-order Butterworth low-pass at ``identify_lowpass_hz`` — on ``y``, ``θ`` and ``ω`` keeps the
equation (it is linear) and removes ``b``, the slow drift of the integrated rate and the slow
moves of the machine's pose below the band, and the sensors' noise above it, leaving the
rocking that tells ``k_b`` and ``c_b`` apart: ``y_f = k_b θ_f + c_b ω_f``. (Noise in the
regressors ``θ_f``, ``ω_f`` biases least squares toward zero, so the band is kept to the
rocking: 0.5 … 3 Hz for the default machine, whose rocking mode lies at 1.3 … 2.4 Hz between a
loaded bucket on soft ground and an empty one on ground twice as stiff.) In relative units,
``ϑ = (k_b/k₀, c_b/c₀)`` with the parameters ``k₀ = k_b``, ``c₀ = c_b`` as the prior, the
regressor is ``φ = (k₀ θ_f, c₀ ω_f)/τ_s`` with the torque scale ``τ_s = k₀ θ_s``
(:data:`PRIOR_TILT`), and recursive least squares with exponential forgetting
``λ = 1 − h/identify_memory`` runs

    e = y_f/τ_s − φᵀϑ,   g = Pφ / (λ + φᵀPφ),   ϑ⁺ = ϑ + g e,   P⁺ = (P − g φᵀP) / λ

starting from ``ϑ = (1, 1)`` and ``P = I``: the prior weighs as much as one sample whose
band-passed tilt swings by ``θ_s``, on a machine of any size (the relative estimate is
homogeneous in the machine's mass). ``k_b_est``, ``c_b_est`` are bounded to
``[k_b_min, k_b_max]`` and ``[c_b_min, c_b_max]``. While a sample is not usable (below) the
band's filters rest at the signals' current values, so a spell in which the equation does not
hold (a lifted edge, a held input) leaves no transient in them: from rest at a sample where the
equation holds, the filtered signals keep it.

**The pendulum form** (``identify_pendulum``, default): once every input has been good and the
tracks on the ground for :data:`PENDULUM_WAIT`, the samples come from the same equation as the
inclinometer reads it (:mod:`models.seat.pendulum_form`): its reading and rate take the place
of ``θ_f``, ``ω_f``, so the regressors hold no gyro noise, and those samples add nothing to the
noise correction's information (below) but its forgetting. Before that, and while the estimate
starts on a lifted edge, the form above.

**When it learns.** A sample updates the estimate only when all of these hold, and otherwise
``ϑ`` and ``P`` stay exactly as they are (no forgetting either, so ``P`` never winds up):

- ``base_identify`` is 1;
- for ``SETTLE_TIME`` (or three times its signal path's latency, if longer) every input has
  been good (finite, in range, not stale), the IMU's rate has not repeated bit for bit from one
  communication step to the next (a frozen or disconnected sensor; a live, noisy one never
  does; internal steps that reuse their communication step's inputs repeat them by design and
  do not count), and the
  whole track length has pressed on the ground (the ground's moment ``tau[1]`` within
  :data:`KERN_SHARE_MAX` of the tracks' kern, :func:`models.seat.coupled.kern_share`; beyond
  the kern an edge lifts and the equation holds only through the inverse law, which needs the
  ground's moment in absolute terms: the model's error in it, the payload's couple most of all,
  then weighs on the estimate), so the filters no longer carry a held, faded, frozen or lifted
  spell. While the estimate is still starting — its stiffness's variance above
  :data:`START_VARIANCE` of the prior's, less information than the prior's own — the tracks'
  moment may reach :data:`KERN_SHARE_START` of the kern (up to 9 % of the track length
  lifted): a machine whose tracks' edge lifts in the seconds before its first hard contact
  learns its ground from them rather than meeting the contact on the file's;
- the base is excited: the filtered elastic and damping torques at the prior's values,
  ``k₀ θ_f`` and ``c₀ ω_f``, swing with a standard deviation over the last ``EXCITATION_TIME``
  (running first and second moments, ``σ² = E[z²] − E[z]²``, summed over the two) of at least
  ``identify_min_torque`` and at least :data:`NOISE_EXCITATION` times what the measured IMU
  noise alone gives there — the swing must stand out of the sensors' noise for a while, not in
  a single noisy sample. The pendulum form's samples are held to the same test on the form's
  own tilt and rate, against the inclinometer's noise (measured on the raw reading as the
  IMU's is on the rate, carried into the band by
  :func:`models.seat.pendulum_form.reading_noise_gains`), not the gyro's, which its
  regressors do not hold. The sensors' noise is a tilt and a rate, whatever the machine, so its
  torque grows with the ground: the default is ``k_b`` times :data:`MIN_TILT_SWING`, 2.25
  times the band-passed swing the shipped sensors' noise gives at 10 Hz conditioning (5.3e-5
  rad; 2.3 kN·m on the shipped machine); the noise's share raises it for a noisier IMU;
- the update is finite (a non-finite one is discarded).

**The IMU's noise.** Its white noise is in ``θ_f``, ``ω_f`` and (through ``−M_11 α``) in
``y_f`` at once, which leans least squares toward zero. With ``identify_noise_correction`` the
estimate in use is the bias-compensated one, ``ϑ_c = (I − P N_φφ)⁻¹ (ϑ − P N_φy)``, with the
noise's information ``N`` accumulated under the same forgetting from the noise variance the unit
measures on the raw rate and the chain's noise gains (:mod:`models.seat.imu_noise`); where the
noise's share of the information exceeds :data:`NOISE_SHARE_MAX` the correction is scaled down
to it (:func:`noise_corrected`).

**The damping in use.** A short burst of rocking (a bucket's impact before its tracks lift)
tells the stiffness long before the damping: the estimate's first jump can leave the damping
tens of percent off for as long as the lift that follows holds the estimate. A model damped
less than the machine rings where the machine does not, which costs the feel more than one
damped too much. So until the damping has been told — its relative standard error
``sqrt(σ_e² P_cc) / c`` below :data:`DAMPING_TOLD_ERROR`, ``σ_e²`` the running mean square of
the normalised innovation (:func:`innovation_mean_square`) — the seat transfer takes the
estimate or the prior's damping, whichever is larger; once told, the estimate
(:func:`damping_in_use`). ``c_b_est`` is the damping in use. The error counts the band's
samples as independent, which they are not, so it understates the error by a constant factor
the threshold was chosen against.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.conditioning.online import (
    BIQUAD,
    biquad_steady_state,
    biquad_step_from,
    butterworth_highpass2,
    butterworth_lowpass2,
    highpass_steady_state,
    running_average,
)
from models.fmu.step_model import Variable
from models.fmu.step_model import parameter as _par
from models.machine import Machine
from models.seat import imu_noise, pendulum_form
from models.seat.pendulum_form import PendulumSignals
from models.vector_layout import VectorLayout, VectorView

#: The band-passed tilt (rad) one sample of which weighs as much as the prior: the relative
#: regression's torque scale is ``k₀`` times it (10 kN·m on the shipped machine), so the prior
#: counts the same against the data on a machine of any size.
PRIOR_TILT = 5.15e-4
#: Shortest good-input spell before the estimate learns again (s).
SETTLE_TIME = 0.3
#: Averaging time of the excitation's running mean square (s).
EXCITATION_TIME = 1.0
#: Largest share of the tracks' kern at which the base's equation is the spring's: the whole
#: track length on the ground, by the model's estimate of the ground's moment. (A margin of
#: 0.9 let the noise in that estimate cut a dig near the kern's edge into short spells and
#: decide which of them the estimate learnt from: models/README.md §4.3.)
KERN_SHARE_MAX = 1.0
#: Largest share of the tracks' kern the estimate learns from while it is starting (the contact
#: length then at least ``1/sqrt(1.2)``, 91 %, of the tracks'), through the inverse law.
KERN_SHARE_START = 1.2
#: The estimate is starting while its stiffness's variance exceeds this share of the prior's.
START_VARIANCE = 0.5
#: The band-passed tilt swing (rad) that ``identify_min_torque``'s default asks for, times the
#: machine file's ``k_b`` (module docstring).
MIN_TILT_SWING = 1.2e-4
#: Time constant of the smoothing of the estimate's rate of change (s).
SETTLING_TIME = 0.1
#: The prior's covariance, in the relative units of ϑ.
PRIOR_COVARIANCE = 1.0
#: Largest share of the information the noise correction takes out (an eigenvalue of
#: ``P N_φφ``): beyond it the band holds more noise than motion, and the correction is scaled
#: down to it.
NOISE_SHARE_MAX = 0.5
#: The least excitation (standard deviation of the band-passed elastic plus damping torque) as
#: a multiple of what the measured IMU noise alone gives there: a noisier sensor than the
#: shipped one raises the threshold with it (module docstring).
NOISE_EXCITATION = 2.25
#: The least damping the regression is relative to, as a time times ``k_b`` (s).
DAMPING_FLOOR_TIME = 1e-12
#: Good input (s) after which the estimate learns from the pendulum form (before it, from the
#: gyro's): the weighting's memory of a lifted or held spell has faded by then; the form's band
#: restarts :data:`SETTLE_TIME` earlier.
PENDULUM_WAIT = 1.0
#: The damping's relative standard error (the least squares' ``σ_e² P_cc``, its samples counted
#: as independent) above which the seat transfer takes no identified damping below the prior's
#: (module docstring, "The damping in use").
DAMPING_TOLD_ERROR = 0.2
#: Averaging time of the running mean square of the normalised innovation, ``σ_e²`` (s).
INNOVATION_TIME = 2.0
#: Default bounds as multiples of the machine file's ``k_b``, ``c_b``.
BOUND_FACTORS = (0.1, 10.0)


def state_layout() -> VectorLayout:
    """The identification's state: ϑ, P (column-major), time since the last bad input, the
    estimate's smoothed rate of change (:func:`unsettled_share`), the running moments E[z],
    E[z²] of the filtered elastic and damping torques, the band's filters' states of θ, ω and
    y (high-pass, low-pass), the noise-corrected estimate, the noise's accumulated information
    (``N_φφ`` three entries, ``N_φy`` the stiffness's), the measured IMU noise variance and its
    sample count, the last two new raw IMU rates, the pendulum form's weighting and its band's
    filters (tilt, rate and ``y``), the normalised innovation's running mean square, whether
    the estimate has learnt from a sample, whether the damping has been told
    (:func:`damping_in_use`), the running moments of the pendulum form's filtered elastic and
    damping torques, the inclinometer's measured noise variance and its sample count, and the
    last two new raw readings."""
    layout = VectorLayout()
    layout.add("theta", 2)
    layout.add("cov", 4)
    layout.add("since_bad", 1)
    layout.add("settling", 1)
    layout.add("moments", 4)
    layout.add("band", 12)
    layout.add("corrected", 2)
    layout.add("noise_info", 4)
    layout.add("noise", 2)
    layout.add("rates", 2)
    layout.add("pendulum", pendulum_form.STATE_SIZE)
    layout.add("pendulum_band", 3 * 4)
    layout.add("innovation", 1)
    layout.add("learnt", 1)
    layout.add("damping_told", 1)
    layout.add("pendulum_moments", 4)
    layout.add("reading_noise", 2)
    layout.add("readings", 2)
    return layout


STATE_SIZE = state_layout().size


def identification_parameters(machine: Machine) -> tuple[Variable, ...]:
    """``base_identify`` and its settings; bounds default to 0.1 … 10 × the machine's values."""
    k_b, c_b = machine.base.k_b, machine.base.c_b
    low, high = BOUND_FACTORS
    return (
        _par("base_identify", "1 = estimate k_b and c_b while running (recursive least squares)"
             " and use the estimates in the seat transfer", 0, type_="Boolean"),
        _par("identify_cond_pass_hz", "pass edge (3 dB) of the low-pass on the signals the"
             " ground's identification reads (its own signal path; independent of"
             " cond_pass_hz)", 10.0, "Hz", lo=0.01, hi=90),
        _par("identify_cond_stop_hz", "stop edge (25 dB) of the low-pass on the signals the"
             " ground's identification reads", 20.0, "Hz", lo=0.02, hi=99),
        _par("identify_memory", "forgetting time of the ground's identification", 20.0, "s",
             lo=0.1, hi=3600),
        _par("identify_highpass_hz", "corner of the high-pass on the base's equation that the"
             " identification fits (below the base's rocking mode)", 0.5, "Hz", lo=0.01, hi=20),
        _par("identify_lowpass_hz", "corner of the low-pass on the base's equation that the"
             " identification fits (above the base's rocking mode)", 3.0, "Hz", lo=0.02, hi=90),
        _par("identify_min_torque", "standard deviation over the last second of the base's"
             " band-passed elastic plus damping torque (at k_b, c_b) below which the estimate"
             " does not learn (default: k_b times 1.2e-4 rad); it also needs 2.25 times the"
             " swing of the noise it measures (the IMU's; in the pendulum form the"
             " inclinometer's)", MIN_TILT_SWING * k_b, "N.m", lo=0, hi=1e9),
        _par("identify_settle_rate", "rate of change of the identified k_b (|d ln k_b/dt|,"
             " smoothed over 0.1 s) at which the coupled model hands the soil's part of the"
             " command wholly to w_ext times the IMU's acceleration, in proportion below it"
             " (0: never)", 8.0, "1/s", lo=0, hi=1e6),
        _par("identify_noise_correction", "1 = take the IMU rate noise's pull out of the"
             " least squares (bias compensation with the noise variance the unit measures on"
             " the IMU rate)", 1, type_="Boolean"),
        _par("identify_pendulum", "1 = fit the base's equation as the inclinometer reads it"
             " (the pendulum's reading in place of the integrated IMU rate, from 1 s of good"
             " input on full track contact); 0 = from the IMU's rate alone", 1,
             type_="Boolean"),
        _par("k_b_min", "lower bound of the identified k_b", low * k_b, "N.m/rad", lo=1e-6,
             hi=1e15),
        _par("k_b_max", "upper bound of the identified k_b", high * k_b, "N.m/rad", lo=1e-6,
             hi=1e15),
        _par("c_b_min", "lower bound of the identified c_b", low * c_b, "N.m.s/rad", lo=0,
             hi=1e15),
        _par("c_b_max", "upper bound of the identified c_b", high * c_b, "N.m.s/rad", lo=0,
             hi=1e15),
    )


def initial_state() -> ca.DM:
    """``ϑ = (1, 1)``, ``P = I``, the rest 0 (moments and filters are set at the first
    sample)."""
    return state_layout().assemble({"theta": ca.DM([1.0, 1.0]),
                                    "cov": ca.vec(PRIOR_COVARIANCE * ca.DM.eye(2)),
                                    "corrected": ca.DM([1.0, 1.0])})


@dataclass(frozen=True)
class RateSample:
    """The IMU's raw rate on this step, for its noise and the glitch check."""

    raw: ca.SX
    """The rate as it came in (after the input checks)."""
    second: ca.SX
    """Its second difference over the last three new samples (:func:`rate_glitch`)."""
    fresh: ca.SX
    """1 when ``raw`` is a new sample (0 on an internal step that reuses the inputs of its
    communication step)."""
    spacing: ca.SX
    """Internal steps since the previous new sample (1 when every step brings one)."""
    restart: ca.SX
    """1 on the first new sample after a bad one (a glitch included): the rates kept start
    again from it."""


@dataclass(frozen=True)
class BaseMeasurement:
    """The base's signals on the common time base."""

    theta: ca.SX
    omega: ca.SX
    moment: ca.SX
    """The ground's moment on its linear law: the model's ``tau[1] = d + M_11 α`` (``α`` the
    IMU's derivative) inside the tracks' kern, through the inverse of the one-sided law beyond
    (module docstring)."""
    M11: ca.SX
    raw_reading: ca.SX
    """The inclinometer's reading as it came in (after the input checks), for its noise."""
    rate: RateSample
    pendulum: PendulumSignals
    """What the pendulum form reads (:mod:`models.seat.pendulum_form`)."""


@dataclass(frozen=True)
class GroundEstimate:
    """The estimate after this step and the identification's next state."""

    k_b: ca.SX
    c_b: ca.SX
    unsettled: ca.SX
    """The share of the soil's part the coupled model hands to the IMU while the estimate
    moves (0 … 1, :func:`unsettled_share`)."""
    state: ca.SX


def _band_passed(signals: list, state: ca.SX, running, band: ca.SX):
    """Each signal through the band's high-pass and low-pass biquads (``band``: the two
    sections, flat); while not ``running`` each filter rests at the signal's current value
    (module docstring)."""
    highpass, lowpass = band[:BIQUAD], band[BIQUAD:]
    out, nexts = [], []
    for i, x in enumerate(signals):
        stored = state[4 * i : 4 * i + 4]
        y, high_next = biquad_step_from(highpass, stored[0:2], x, running, highpass_steady_state)
        # at rest the high-pass gives 0, so the low-pass rests at 0 too
        y, low_next = biquad_step_from(lowpass, stored[2:4], y, running, biquad_steady_state)
        out.append(y)
        nexts += [high_next, low_next]
    return out, ca.vertcat(*nexts)


def constants_layout() -> VectorLayout:
    """What the identification's step needs of its parameters alone, computed once by ``init``
    (:func:`constants`): the band's two biquads, the forgetting factor, the bounds of ϑ, the
    excitation's least variance, the settling time, the hand-over's rate and whether it is on,
    the IMU noise's gains into the band and what they give the excitation's variance per unit
    noise variance (``k₀² g_θθ + c₀² g_ωω``), the same for the inclinometer's noise in the
    pendulum form (:func:`models.seat.pendulum_form.reading_noise_gains`)."""
    layout = VectorLayout()
    layout.add("band", 2 * BIQUAD)
    layout.add("forget", 1)
    layout.add("bounds", 4)
    layout.add("min_spread", 1)
    layout.add("settle", 1)
    layout.add("settle_rate", 1)
    layout.add("settle_on", 1)
    layout.add("noise_gains", 4)
    layout.add("noise_spread_gain", 1)
    layout.add("pendulum", pendulum_form.CONSTANTS_SIZE)
    layout.add("reading_spread_gain", 1)
    return layout


CONSTANTS_SIZE = constants_layout().size


def constants(P: VectorView, latency, h: float, lowpass_order, lowpass_corner,
              f_lag) -> ca.SX:
    """The identification's constants (:func:`constants_layout`) from its parameters and the
    conditioning's ``latency``, its low-pass (order, analog corner in rad/s) and force-lag
    alignment ``f_lag``, for ``init``."""
    fs = 1.0 / h
    band_highpass = 2.0 * fs * ca.tan(np.pi * P["identify_highpass_hz"] / fs)
    band_lowpass = 2.0 * fs * ca.tan(np.pi * P["identify_lowpass_hz"] / fs)
    c0 = prior_damping(P)
    low, high = P["k_b_min"] / P["k_b"], P["k_b_max"] / P["k_b"]
    c_low, c_high = P["c_b_min"] / c0, P["c_b_max"] / c0
    gains = imu_noise.noise_gains(
        lowpass_order, lowpass_corner, f_lag, band_highpass, band_lowpass,
        P["pitch_blend_time"], P["inclinometer[2]"], ca.fmax(P["gravity"], 1e-9), h)
    reading_gains = pendulum_form.reading_noise_gains(
        lowpass_order, lowpass_corner, f_lag, band_highpass, band_lowpass,
        pendulum_form.weight_time(P), h)
    k0 = P["k_b"]
    return constants_layout().assemble({
        "band": ca.vertcat(butterworth_highpass2(P["identify_highpass_hz"], 1.0 / h),
                           butterworth_lowpass2(P["identify_lowpass_hz"], 1.0 / h)),
        "forget": 1.0 - h / P["identify_memory"],
        "bounds": ca.vertcat(low, high, c_low, c_high),
        "min_spread": P["identify_min_torque"] ** 2,
        "settle": ca.fmax(SETTLE_TIME, 3.0 * latency),
        "settle_rate": ca.fmax(P["identify_settle_rate"], 1e-300),
        "settle_on": P["identify_settle_rate"] > 0,
        "noise_gains": gains,
        "noise_spread_gain": k0 * k0 * gains[0] + c0 * c0 * gains[2],
        "pendulum": pendulum_form.constants(P, h),
        "reading_spread_gain": k0 * k0 * reading_gains[0] + c0 * c0 * reading_gains[1],
    })


def identify_ground(state: ca.SX, base: BaseMeasurement, inputs_good, kern, started,
                    P: VectorView, constant: ca.SX, h: float) -> GroundEstimate:
    """One step of the ground's identification (module docstring); ``inputs_good`` says the
    inputs are good and the IMU's rate did not repeat, ``kern`` is the ground's moment's share
    of the tracks' kern; ``constant`` holds what its parameters alone give
    (:func:`constants`)."""
    S = state_layout().view(state)
    K = constants_layout().view(constant)
    theta_est, cov = S["theta"], ca.reshape(S["cov"], 2, 2)
    noise = rate_noise(state, base.rate, inputs_good, kern, started, h)
    usable, since_bad, three_usable = noise.usable, noise.since_bad, noise.three_usable
    variance, count = noise.variance, noise.count
    k0, c0 = P["k_b"], prior_damping(P)
    forget = K["forget"]

    y = -base.moment
    running = ca.logic_and(started, usable)
    (theta_f, omega_f, y_f), band_next = _band_passed([base.theta, base.omega, y], S["band"],
                                                      running, K["band"])
    torques = ca.vertcat(k0 * theta_f, c0 * omega_f)
    moments = running_moments(S["moments"], torques, started, h)
    spacing = base.rate.spacing
    gains = K["noise_gains"]
    noise_spread = variance * K["noise_spread_gain"]
    reading_variance, reading_count = imu_noise.updated_variance(
        S["reading_noise"][0], S["reading_noise"][1],
        imu_noise.second_difference(base.raw_reading, S["readings"]), three_usable, spacing, h)
    reading_spread = reading_variance * K["reading_spread_gain"]

    equation = pendulum_form.pendulum_equation(S["pendulum"], base.pendulum, started,
                                               K["pendulum"])
    (tilt_p, rate_p, y_p), pendulum_band_next = _band_passed(
        [equation.tilt, equation.rate, equation.y], S["pendulum_band"],
        ca.logic_and(running, since_bad >= PENDULUM_WAIT - SETTLE_TIME), K["band"])
    pendulum = ca.logic_and(ca.logic_and(P["identify_pendulum"] > 0.5, kern <= KERN_SHARE_MAX),
                            since_bad >= PENDULUM_WAIT)
    pendulum_torques = ca.vertcat(k0 * tilt_p, c0 * rate_p)
    pendulum_moments = running_moments(S["pendulum_moments"], pendulum_torques, started, h)
    excited = ca.if_else(pendulum,
                         is_excited(pendulum_moments, reading_spread, K["min_spread"]),
                         is_excited(moments, noise_spread, K["min_spread"]))

    torque_unit = k0 * PRIOR_TILT
    phi = ca.if_else(pendulum, pendulum_torques, torques) / torque_unit
    error = ca.if_else(pendulum, y_p, y_f) / torque_unit - ca.dot(phi, theta_est)
    P_phi = cov @ phi
    gain = P_phi / (forget + ca.dot(phi, P_phi))
    theta_new = theta_est + gain * error
    cov_new = (cov - gain @ P_phi.T) / forget
    cov_new = 0.5 * (cov_new + cov_new.T)
    bounds = K["bounds"]
    theta_new = _bounded(theta_new, bounds)
    candidate = ca.vertcat(theta_new, ca.vec(cov_new))
    finite = ca.mmax(ca.fabs(candidate)) <= 1e300
    learning = ca.logic_and(
        ca.logic_and(ca.logic_and(P["base_identify"] > 0.5, started), since_bad >= K["settle"]),
        ca.logic_and(excited, finite),
    )
    kept = ca.vertcat(theta_est, S["cov"])
    learned = ca.if_else(learning, candidate, kept)

    info = noise_information(S["noise_info"], variance, gains, k0, c0, base.M11, forget)
    # the pendulum form's regressors hold no gyro noise: its samples only forget
    info = ca.if_else(pendulum, forget * S["noise_info"], info)
    info = ca.if_else(learning, info, S["noise_info"])
    corrected = noise_corrected(learned[0:2], ca.reshape(learned[2:6], 2, 2), info, bounds)
    correct = ca.logic_and(P["identify_noise_correction"] > 0.5,
                           ca.mmax(ca.fabs(corrected)) <= 1e300)
    corrected = ca.if_else(learning, ca.if_else(correct, corrected, learned[0:2]),
                           S["corrected"])
    settling, unsettled = unsettled_share(S["settling"], S["corrected"][0], corrected[0],
                                          K["settle_rate"], K["settle_on"], h)
    in_bounds = _bounded(corrected, bounds)
    innovation = innovation_mean_square(S["innovation"], S["learnt"] > 0.5, error,
                                        forget + ca.dot(phi, P_phi), learning, h)
    learnt = ca.logic_or(S["learnt"] > 0.5, learning)
    c_used, told = damping_in_use(in_bounds[1], S["damping_told"] > 0.5, learnt, innovation,
                                  learned[5], bounds)
    return GroundEstimate(
        k_b=in_bounds[0] * k0, c_b=c_used * c0, unsettled=unsettled,
        state=ca.vertcat(learned, since_bad, settling, moments, band_next, corrected, info,
                         variance, count,
                         noise.rates,
                         equation.state, pendulum_band_next, innovation, learnt, told,
                         pendulum_moments, reading_variance, reading_count,
                         _kept_samples(S["readings"], base.raw_reading, base.rate)),
    )


@dataclass(frozen=True)
class RateNoise:
    """The IMU rate's noise as measured after this step, and when it was measured."""

    usable: ca.SX
    """The inputs are good and the base's equation holds (:func:`on_the_spring`)."""
    since_bad: ca.SX
    """Time (s) since the step was last not ``usable``."""
    three_usable: ca.SX
    """The last three new samples were all ``usable``: this one joined the measurement."""
    variance: ca.SX
    count: ca.SX
    rates: ca.SX
    """The last two new raw rates after this step."""


def rate_noise(state: ca.SX, rate: RateSample, inputs_good, kern, started,
               h: float) -> RateNoise:
    """The IMU rate's white noise, measured on its second difference over three new samples
    while the inputs are good and the tracks are on the spring (``kern``, the ground's moment's
    share of the tracks' kern): what the glitch check (:func:`rate_glitch`) and the least
    squares' noise correction read."""
    S = state_layout().view(state)
    usable = ca.logic_and(inputs_good, on_the_spring(kern, S["cov"][0]))
    since_bad = ca.if_else(usable, S["since_bad"] + h, 0.0)
    three_usable = ca.logic_and(ca.logic_and(ca.logic_and(started, usable), rate.fresh),
                                since_bad >= (2.0 * rate.spacing + 0.5) * h)
    variance, count = imu_noise.updated_variance(S["noise"][0], S["noise"][1], rate.second,
                                                 three_usable, rate.spacing, h)
    return RateNoise(usable, since_bad, three_usable, variance, count,
                     _kept_samples(S["rates"], rate.raw, rate))


def told_ground_state(state: ca.SX, rate: RateSample, inputs_good, kern, started,
                      h: float) -> ca.SX:
    """The identification's state after a step on a told ground (``base_identify`` 0, which is
    not tunable): only the IMU rate's noise, the last two new rates and the time since the
    last bad input move, for the glitch check; the estimate and its filters, never read on a
    told ground, stay as they are."""
    layout = state_layout()
    S = layout.view(state)
    noise = rate_noise(state, rate, inputs_good, kern, started, h)
    return layout.assemble({name: S[name] for name in layout.slices} | {
        "since_bad": noise.since_bad, "noise": ca.vertcat(noise.variance, noise.count),
        "rates": noise.rates})


def _kept_samples(kept: ca.SX, sample, rate: RateSample) -> ca.SX:
    """The last two new raw samples after this step: both the sample itself on a restart (the
    first new sample after a bad one), the sample and the newer kept one on a new sample."""
    return ca.if_else(rate.restart, ca.vertcat(sample, sample),
                      ca.if_else(rate.fresh, ca.vertcat(sample, kept[0]), kept))


def running_moments(moments: ca.SX, torques: ca.SX, started, h: float) -> ca.SX:
    """The running first and second moments ``E[z]``, ``E[z²]`` over :data:`EXCITATION_TIME` of
    the two filtered torques ``z`` (set to the sample's at the first step)."""
    now = ca.vertcat(torques, torques**2)
    return ca.if_else(started, running_average(moments, now, h, EXCITATION_TIME), now)


def is_excited(moments: ca.SX, noise_spread, min_spread):
    """Whether the two torques' summed variance ``σ² = E[z²] − E[z]²`` over the running moments
    reaches ``min_spread`` and :data:`NOISE_EXCITATION` squared times what the sensors' noise
    alone gives (``noise_spread``)."""
    spread = ca.sum1(moments[2:4] - moments[0:2] ** 2)
    return ca.logic_and(spread >= min_spread, spread >= NOISE_EXCITATION**2 * noise_spread)


def innovation_mean_square(mean_square, learnt, error, predicted, learning, h: float):
    """The running mean square, over :data:`INNOVATION_TIME`, of the normalised innovation
    ``e² / (λ + φᵀPφ)`` of the samples learnt from (``predicted`` the denominator): the
    regression's residual variance ``σ_e²``, from the first such sample (until then, while not
    ``learnt``, it is that sample's). A sample is counted at most 1e300, so that the mean
    stays finite whatever the error."""
    sample = ca.fmin(error * error / predicted, 1e300)
    updated = ca.if_else(learnt, running_average(mean_square, sample, h, INNOVATION_TIME),
                         sample)
    return ca.if_else(learning, updated, mean_square)


def damping_in_use(damping, told_before, learnt, innovation, cov_cc, bounds: ca.SX):
    """``(c, told)``: the damping the seat transfer takes (relative to the prior, as ϑ) and
    whether the data have told it. It is told, and stays told, once the estimate has learnt and
    its relative standard error ``sqrt(σ_e² P_cc) / c`` is below :data:`DAMPING_TOLD_ERROR`;
    until then the damping in use is the estimate or the prior's, whichever is larger (within
    the bounds): a short burst of rocking tells the stiffness long before the damping, and a
    model damped less than the machine rings where the machine does not (module docstring)."""
    told = ca.logic_or(told_before, ca.logic_and(
        learnt, innovation * cov_cc < (DAMPING_TOLD_ERROR * damping) ** 2))
    untold = ca.fmax(damping, ca.fmin(1.0, bounds[3]))
    return ca.if_else(told, damping, untold), told


def on_the_spring(kern, stiffness_variance):
    """Whether the base's equation holds well enough to learn from: the ground's moment within
    :data:`KERN_SHARE_MAX` of the tracks' kern, or within :data:`KERN_SHARE_START` while the
    estimate is starting (its stiffness's variance above :data:`START_VARIANCE` of the
    prior's)."""
    starting = stiffness_variance > START_VARIANCE * PRIOR_COVARIANCE
    return ca.logic_or(kern <= KERN_SHARE_MAX,
                       ca.logic_and(starting, kern <= KERN_SHARE_START))


def rate_glitch(rate, state: ca.SX, spacing):
    """``(glitch, second)``: the second difference of the raw IMU ``rate`` from the last two new
    rates (in the identification's ``state``), and whether it is beyond what the measured noise
    allows (:func:`models.seat.imu_noise.is_glitch`): an implausible sample, which the input
    checks then hold. ``spacing``: internal steps per new sample."""
    S = state_layout().view(state)
    second = imu_noise.second_difference(rate, S["rates"])
    return imu_noise.is_glitch(second, S["noise"][0], S["noise"][1], spacing), second


def prior_damping(P: VectorView):
    """The damping ``c₀`` the regression is relative to: the parameter ``c_b``, or
    :data:`DAMPING_FLOOR_TIME` times ``k_b`` where ``c_b`` is 0 (a ground without damping: the
    default bounds, multiples of 0, then keep the estimate at 0 while ``k_b`` is learnt)."""
    return ca.fmax(P["c_b"], DAMPING_FLOOR_TIME * P["k_b"])


def noise_information(info: ca.SX, variance, gains: ca.SX, k0, c0, M11, forget) -> ca.SX:
    """The IMU noise's accumulated share of the least squares' information after one more
    sample, in the regression's relative units: ``N_φφ`` (θθ, θω, ωω) and ``N_φy`` (θ), each
    ``λ N + σ² g`` (``y``'s noise is ``−M₁₁ α``'s; ``g_ωα`` is 0, :mod:`models.seat.imu_noise`).
    """
    g_tt, g_tw, g_ww, g_ta = (gains[i] for i in range(4))
    scale = variance / (k0 * PRIOR_TILT) ** 2
    sample = scale * ca.vertcat(k0 * k0 * g_tt, k0 * c0 * g_tw, c0 * c0 * g_ww,
                                -M11 * k0 * g_ta)
    return forget * info + sample


def noise_corrected(theta_ls: ca.SX, cov: ca.SX, info: ca.SX, bounds: ca.SX) -> ca.SX:
    """The bias-compensated estimate ``(I − P N_φφ)⁻¹ (ϑ − P N_φy)`` from the least squares'
    ``ϑ`` and ``P`` (models/README.md §4.3), with ``N`` scaled down where the noise's share
    ``ρ`` (the largest eigenvalue of ``P N_φφ``) exceeds :data:`NOISE_SHARE_MAX`; bounded as
    the estimate is."""
    N = ca.vertcat(ca.horzcat(info[0], info[1]), ca.horzcat(info[1], info[2]))
    PN = cov @ N
    half_trace = 0.5 * (PN[0, 0] + PN[1, 1])
    det = PN[0, 0] * PN[1, 1] - PN[0, 1] * PN[1, 0]
    share = half_trace + ca.sqrt(ca.fmax(half_trace**2 - det, 0.0))
    scale = ca.if_else(share > NOISE_SHARE_MAX, NOISE_SHARE_MAX / share, 1.0)
    A = ca.DM.eye(2) - scale * PN
    rhs = theta_ls - scale * (cov @ ca.vertcat(info[3], 0.0))
    det_A = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    theta = ca.vertcat(A[1, 1] * rhs[0] - A[0, 1] * rhs[1],
                       A[0, 0] * rhs[1] - A[1, 0] * rhs[0]) / det_A
    return _bounded(theta, bounds)


def _bounded(theta: ca.SX, bounds: ca.SX) -> ca.SX:
    """``ϑ`` clipped to the bounds ``(k low, k high, c low, c high)``."""
    return ca.vertcat(ca.fmin(ca.fmax(theta[0], bounds[0]), bounds[1]),
                      ca.fmin(ca.fmax(theta[1], bounds[2]), bounds[3]))


def unsettled_share(settling, k_before, k_after, settle_rate, settle_on, h: float):
    """The estimate's rate of change ``ρ = |Δ ln k_b| / h`` smoothed over
    :data:`SETTLING_TIME` (first order) and the share ``min(1, ρ / identify_settle_rate)`` of
    the soil's part that the coupled model hands to the IMU while the ground in use moves that
    fast (0 unless ``settle_on``); returns ``(ρ, share)``. The estimates are positive (their
    lower bound is)."""
    change = ca.fabs(ca.log(k_after) - ca.log(k_before)) / h
    rate = running_average(settling, change, h, SETTLING_TIME)
    share = ca.if_else(settle_on, ca.fmin(1.0, rate / settle_rate), 0.0)
    return rate, share
