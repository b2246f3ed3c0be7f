"""The base's equation as the inclinometer reads it (models/README.md §4.3, the pendulum form).

The pendulum inclinometer at height ``r_y`` on link 1 reads ``p = θ − τ α`` (``τ = r_y/g``;
the terms of second order stay within 1 % of ``τ α`` even at a bucket's landing, §4.4).
Applying ``1 − τ s²`` to the base's equation ``M₁₁ α + c_b ω + k_b θ + b + d = 0`` puts the
tilt and the rate wholly in the pendulum's reading:

    k_b p + c_b ṗ + b = −(1 − τ s²)[d] − (1 − τ s²)[M₁₁ α]
    (1 − τ s²)[M₁₁ α] = M₁₁ p̈ + τ M̈₁₁ α − 2τ (Ṁ₁₁ α)˙

The gyro's rate then enters only through the small terms in ``Ṁ₁₁``, ``M̈₁₁``, so the regressors
hold the inclinometer's noise (0.1 mrad) instead of the integrated gyro's, and nothing leans the
estimate toward zero. ``d`` is the driving torque under the tracks' linear law (the ground's
moment through the inverse of the one-sided law where an edge has lifted,
:func:`models.seat.coupled.linear_ground_moment`, less ``M₁₁ α``), so that the equation holds as
nearly as the model allows while the filters below remember a lifted spell.

Every term passes one weighting ``W = 1/(1 + r s)²`` (critically damped, its corner at
:data:`WEIGHT_HZ`, or at the pendulum's own ``1/√τ`` if higher): ``1 − τ s²`` lifts the rocking
at 2 Hz thirty-fold, eleven times more than the band's lower edge, which would weigh the fit
toward the band's top, where the force estimate's timing and the model's coupling are least
right; ``W`` undoes most of that lift. The reading may have passed a first-order low-pass of
the sensor's own (``inclinometer_lag``): the drive and the inertia terms then pass the same lag
first. The derivatives are the weighted filters' own (bilinear transforms of ``W``,
``s W``, ``s² W`` and ``(1 − τ s²) W``), never a difference of raw samples: a raw ``τ d̈`` holds
the encoders' noise amplified by ``τ Ω⁴`` and would restart the band's filters on it. Since
``M₁₁`` varies with the pose, ``W[M₁₁ p̈] = M₁₁ W[p̈] − Ṁ₁₁ W₁[p̈]`` to first order, ``W₁ =
2r/(1 + r s)³`` the weighting's own mean-delay moment (its mean delay ``2r``, 0.45 s at 0.7 Hz,
is long against the pose's moves). These filters run continuously (they rest only at the first
sample); the band-pass after them rests while the equation does not hold, as the gyro form's
does.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.conditioning.online import (
    BIQUAD,
    bilinear_second_order,
    biquad_steady_state,
    biquad_step_from,
    first_order_lag,
    highpass_steady_state,
)
from models.seat import imu_noise
from models.vector_layout import VectorLayout, VectorView

#: Corner of the weighting ``W`` (Hz) unless the pendulum's own ``1/(2π√τ)`` is higher.
WEIGHT_HZ = 0.7
#: Highest corner of the weighting (Hz): an inclinometer at the pivot (``τ = 0``) still gets
#: derivatives from a filter, not from raw samples.
WEIGHT_MAX_HZ = 10.0
#: The weighted signals: the reading (for the tilt), the reading (for the rate), the drive,
#: the reading (for the acceleration), ``M̈₁₁ α``, ``Ṁ₁₁ α``.
SIGNALS = 6
#: The signals that pass the inclinometer's own lag first (the drive and the two inertia
#: terms: the reading has passed it in the sensor).
LAGGED = 3


def state_layout() -> VectorLayout:
    """The weighting's filters, the first-order section of its mean-delay moment and the
    sensor's lag on three signals (two states each)."""
    layout = VectorLayout()
    layout.add("weighted", 2 * SIGNALS)
    layout.add("moment", 2)
    layout.add("lagged", 2 * LAGGED)
    return layout


STATE_SIZE = state_layout().size


def constants_layout() -> VectorLayout:
    """The four weighted filters' biquads, the moment section (``1/(1 + r s)``) and its gain
    ``2r``, ``τ``, and the sensor's lag."""
    layout = VectorLayout()
    layout.add("tilt", BIQUAD)
    layout.add("rate", BIQUAD)
    layout.add("accel", BIQUAD)
    layout.add("drive", BIQUAD)
    layout.add("moment", BIQUAD)
    layout.add("moment_gain", 1)
    layout.add("lever", 1)
    layout.add("sensor_lag", BIQUAD)
    return layout


CONSTANTS_SIZE = constants_layout().size


def _weighted_biquad(n0, n1, n2, r, h: float) -> ca.SX:
    """Bilinear transform of ``(n0 + n1 s + n2 s²) / (1 + r s)²``."""
    return ca.vertcat(*bilinear_second_order((n0, n1, n2), (1.0, 2.0 * r, r * r), 1.0 / h))


def _lever(P: VectorView):
    """``τ = r_y/g`` (s²)."""
    return ca.fmax(P["inclinometer[2]"], 0.0) / ca.fmax(P["gravity"], 1e-9)


def weight_time(P: VectorView):
    """The weighting's time constant ``r`` (s): its corner at :data:`WEIGHT_HZ` or at the
    pendulum's own ``1/(2π√τ)`` if higher, at most :data:`WEIGHT_MAX_HZ`."""
    return ca.fmax(ca.fmin(ca.sqrt(_lever(P)), 1.0 / (2.0 * np.pi * WEIGHT_HZ)),
                   1.0 / (2.0 * np.pi * WEIGHT_MAX_HZ))


def reading_noise_gains(lowpass_order, lowpass_corner, f_lag, highpass_corner,
                        band_lowpass_corner, r, h: float) -> ca.SX:
    """``(g_pp, g_ṗṗ)``: the variances, per unit variance of the reading's white noise, that
    the noise leaves in the form's band-passed tilt ``B[W[p]]`` and rate ``B[sW[p]]``, behind
    the identification's conditioning (the corners and ``f_lag`` as
    :func:`models.seat.imu_noise.band_power`'s, ``r`` the weighting's time constant):
    ``(1/π) ∫ |L C B|² |W|² (1, ω_a²) dΩ``, ``|W|² = 1/(1 + r² ω_a²)²`` at the bilinear
    transform's analog frequency ``ω_a``. Their cross term vanishes (``sW`` is ``W`` times
    ``j ω_a``)."""
    tilt, rate = 0.0, 0.0
    for analog, _, _, _, w in imu_noise.band_power(lowpass_order, lowpass_corner, f_lag,
                                                   highpass_corner, band_lowpass_corner, h):
        weighted = w / (1.0 + (r * analog) ** 2) ** 2
        tilt = tilt + weighted
        rate = rate + weighted * analog**2
    return ca.vertcat(tilt, rate)


def constants(P: VectorView, h: float) -> ca.SX:
    """The pendulum form's constants (:func:`constants_layout`) from the inclinometer's height,
    its lag and gravity, for ``init``."""
    lever = _lever(P)
    r = weight_time(P)
    return constants_layout().assemble({
        "tilt": _weighted_biquad(1.0, 0.0, 0.0, r, h),
        "rate": _weighted_biquad(0.0, 1.0, 0.0, r, h),
        "accel": _weighted_biquad(0.0, 0.0, 1.0, r, h),
        "drive": _weighted_biquad(1.0, 0.0, -lever, r, h),
        "moment": first_order_lag(r, 1.0 / h),
        "moment_gain": 2.0 * r,
        "lever": lever,
        "sensor_lag": first_order_lag(P["inclinometer_lag"], 1.0 / h),
    })


@dataclass(frozen=True)
class PendulumSignals:
    """What the pendulum form reads on the identification's common time base."""

    reading: ca.SX
    """The inclinometer's conditioned reading."""
    drive: ca.SX
    """The driving torque under the tracks' linear law (module docstring)."""
    alpha: ca.SX
    """The IMU's pitch acceleration (for the small terms in ``Ṁ₁₁``, ``M̈₁₁``)."""
    M11: ca.SX
    M11_rate: ca.SX
    M11_accel: ca.SX


@dataclass(frozen=True)
class PendulumEquation:
    """The weighted equation ``y = k_b tilt + c_b rate + b`` and the next state."""

    tilt: ca.SX
    rate: ca.SX
    y: ca.SX
    state: ca.SX


def pendulum_equation(state: ca.SX, signals: PendulumSignals, started,
                      constant: ca.SX) -> PendulumEquation:
    """One step of the weighted pendulum form (module docstring)."""
    S = state_layout().view(state)
    K = constants_layout().view(constant)
    lagged, lagged_next = [], []
    for i, x in enumerate([signals.drive, signals.M11_accel * signals.alpha,
                           signals.M11_rate * signals.alpha]):
        y, following = biquad_step_from(K["sensor_lag"], S["lagged"][2 * i : 2 * i + 2], x,
                                        started, biquad_steady_state)
        lagged.append(y)
        lagged_next.append(following)
    drive, curvature, slope = lagged
    # each filter with the rest of its DC gain: 1 for W and (1 − τs²)W, 0 for sW and s²W
    inputs = [(K["tilt"], signals.reading, biquad_steady_state),
              (K["rate"], signals.reading, highpass_steady_state),
              (K["drive"], drive, biquad_steady_state),
              (K["accel"], signals.reading, highpass_steady_state),
              (K["tilt"], curvature, biquad_steady_state),
              (K["rate"], slope, highpass_steady_state)]
    out, nexts = [], []
    for i, (coeffs, x, rest) in enumerate(inputs):
        y, following = biquad_step_from(coeffs, S["weighted"][2 * i : 2 * i + 2], x, started, rest)
        out.append(y)
        nexts.append(following)
    # W[p], sW[p], (1 − τs²)W[d], s²W[p], W[M̈₁₁ α], sW[Ṁ₁₁ α]
    tilt, rate, drive, accel, inertia_curvature, inertia_rate = out
    lowpassed, moment_next = biquad_step_from(K["moment"], S["moment"], accel, started,
                                              biquad_steady_state)
    moment = K["moment_gain"] * lowpassed
    lever = K["lever"]
    inertial = signals.M11 * accel - signals.M11_rate * moment
    y = -drive - inertial - lever * inertia_curvature + 2.0 * lever * inertia_rate
    return PendulumEquation(tilt, rate, y, ca.vertcat(*nexts, moment_next, *lagged_next))
