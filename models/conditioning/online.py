"""Causal filter building blocks as CasADi expressions, for step functions (models/README.md §4).

The online conditioning runs inside the FMU, so the filter *design* (``buttord`` sizing and the
bilinear transform) is written here symbolically in the edges: the same generated C serves any
``cond_pass_hz``/``cond_stop_hz``. It reproduces ``scipy.signal.buttord`` + ``butter`` exactly
(same poles, zeros at z = −1, unit DC gain) up to ``MAX_ORDER``; the tests compare the two.

Sections are biquads ``[b0, b1, b2, a1, a2]`` run in transposed direct form II, two states each.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from models.conditioning.stencil import NINE_POINT

#: Highest low-pass order the online conditioning realises (four biquads and a first order).
MAX_ORDER = 8
#: Sections of the online low-pass: MAX_ORDER // 2 biquads, then one first-order slot.
LOWPASS_SECTIONS = MAX_ORDER // 2 + 1
BIQUAD = 5
IDENTITY = (1.0, 0.0, 0.0, 0.0, 0.0)


def buttord_order(pass_hz, stop_hz, fs, ripple_db: float, attenuation_db: float):
    """The order ``scipy.signal.buttord`` chooses (not capped; numbers or CasADi expressions)."""
    pass_w = ca.tan(np.pi * pass_hz / fs)
    stop_w = ca.tan(np.pi * stop_hz / fs)
    g_pass = 10.0 ** (0.1 * ripple_db)
    g_stop = 10.0 ** (0.1 * attenuation_db)
    return ca.ceil(
        ca.log10((g_stop - 1.0) / (g_pass - 1.0)) / (2.0 * ca.log10(stop_w / pass_w))
    )


def butterworth_corner(order, pass_hz, fs, ripple_db: float):
    """Pre-warped analog corner (rad/s) of a Butterworth of ``order`` with ``ripple_db`` at the
    pass edge, as ``buttord`` places it: ``ω_c = 2 fs (10^(0.1 r) − 1)^(−1/(2N)) tan(π f_p/fs)``."""
    g_pass = 10.0 ** (0.1 * ripple_db)
    return 2.0 * fs * (g_pass - 1.0) ** (-1.0 / (2.0 * order)) * ca.tan(np.pi * pass_hz / fs)


def _biquad_lowpass(zeta, omega_c, fs) -> list:
    """Bilinear transform of ``omega_c² / (s² + 2 zeta omega_c s + omega_c²)``."""
    k = 2.0 * fs
    a0 = k * k + 2.0 * zeta * omega_c * k + omega_c * omega_c
    g = omega_c * omega_c / a0
    return [g, 2.0 * g, g, 2.0 * (omega_c * omega_c - k * k) / a0,
            (k * k - 2.0 * zeta * omega_c * k + omega_c * omega_c) / a0]


def _bilinear_first_order(num, den, fs) -> list:
    """Bilinear transform of ``(n0 + n1 s) / (d0 + d1 s)`` as a biquad with b2 = a2 = 0."""
    k = 2.0 * fs
    (n0, n1), (d0, d1) = num, den
    a0 = d0 + d1 * k
    return [(n0 + n1 * k) / a0, (n0 - n1 * k) / a0, 0.0, (d0 - d1 * k) / a0, 0.0]


def bilinear_second_order(num, den, fs) -> list:
    """Bilinear transform of ``(n0 + n1 s + n2 s²) / (d0 + d1 s + d2 s²)`` as a biquad."""
    k = 2.0 * fs
    (n0, n1, n2), (d0, d1, d2) = num, den
    a0 = d0 + d1 * k + d2 * k * k
    return [(n0 + n1 * k + n2 * k * k) / a0, (2.0 * n0 - 2.0 * n2 * k * k) / a0,
            (n0 - n1 * k + n2 * k * k) / a0, (2.0 * d0 - 2.0 * d2 * k * k) / a0,
            (d0 - d1 * k + d2 * k * k) / a0]


def _first_order_lowpass(omega_c, fs) -> list:
    """Bilinear transform of ``omega_c / (s + omega_c)`` as a biquad with b2 = a2 = 0."""
    return _bilinear_first_order((omega_c, 0.0), (omega_c, 1.0), fs)


def butterworth_lowpass_sections(order, omega_c, fs) -> ca.SX:
    """``LOWPASS_SECTIONS`` biquads (5 coefficients each, flat) of a Butterworth low-pass.

    Biquad slot k (1-based) is active when ``2k ≤ order``; the last slot is the first-order
    section, active for odd orders; inactive slots are the identity. ``order`` may be symbolic.
    """
    coefficients = []
    for k in range(1, MAX_ORDER // 2 + 1):
        zeta = ca.sin((2 * k - 1) * np.pi / (2.0 * order))
        active = 2 * k <= order
        section = _biquad_lowpass(zeta, omega_c, fs)
        coefficients += [ca.if_else(active, c, i) for c, i in zip(section, IDENTITY, strict=True)]
    odd = ca.fmod(order, 2) == 1
    section = _first_order_lowpass(omega_c, fs)
    coefficients += [ca.if_else(odd, c, i) for c, i in zip(section, IDENTITY, strict=True)]
    return ca.vertcat(*coefficients)


def butterworth_dc_group_delay(order, omega_c):
    """Group delay at DC (s) of the Butterworth low-pass: ``Σ 2ζ_k/ω_c`` (+ ``1/ω_c`` if odd).

    The bilinear transform keeps the delay at DC of the pre-warped analog prototype.
    """
    total = 0
    for k in range(1, MAX_ORDER // 2 + 1):
        zeta = ca.sin((2 * k - 1) * np.pi / (2.0 * order))
        total = total + ca.if_else(2 * k <= order, 2.0 * zeta / omega_c, 0.0)
    return total + ca.if_else(ca.fmod(order, 2) == 1, 1.0 / omega_c, 0.0)


def butterworth_lowpass2(corner_hz, fs) -> ca.SX:
    """A 2nd-order Butterworth low-pass biquad at ``corner_hz``; identity when the corner is
    not positive (the option is off)."""
    omega_c = 2.0 * fs * ca.tan(np.pi * ca.fmax(corner_hz, 1e-6) / fs)
    section = _biquad_lowpass(np.sqrt(0.5), omega_c, fs)
    on = corner_hz > 0
    return ca.vertcat(*[ca.if_else(on, c, i) for c, i in zip(section, IDENTITY, strict=True)])


def butterworth_highpass2(corner_hz, fs) -> ca.SX:
    """A 2nd-order Butterworth high-pass biquad at ``corner_hz`` (bilinear transform of
    ``s² / (s² + √2 ω_c s + ω_c²)``, pre-warped corner)."""
    k = 2.0 * fs
    omega_c = k * ca.tan(np.pi * corner_hz / fs)
    low = _biquad_lowpass(np.sqrt(0.5), omega_c, fs)
    a0 = k * k + np.sqrt(2.0) * omega_c * k + omega_c * omega_c
    g = k * k / a0
    return ca.vertcat(g, -2.0 * g, g, low[3], low[4])


def highpass_steady_state(coeffs: ca.SX, x) -> ca.SX:
    """The state of a high-pass biquad (zero DC gain) resting at constant input ``x`` (output
    0)."""
    return ca.vertcat(-coeffs[0] * x, coeffs[2] * x)


def bandstop2(low_hz, high_hz, fs, enabled) -> ca.SX:
    """Band-stop biquad ``(s² + Ω1Ω2) / (s² + (Ω2 − Ω1)s + Ω1Ω2)`` (pre-warped edges,
    bilinear); identity when ``enabled`` is 0."""
    k = 2.0 * fs
    w1 = k * ca.tan(np.pi * low_hz / fs)
    w2 = k * ca.tan(np.pi * high_hz / fs)
    w0sq = w1 * w2
    bw = w2 - w1
    a0 = k * k + bw * k + w0sq
    section = [(k * k + w0sq) / a0, 2.0 * (w0sq - k * k) / a0, (k * k + w0sq) / a0,
               2.0 * (w0sq - k * k) / a0, (k * k - bw * k + w0sq) / a0]
    on = enabled > 0.5
    return ca.vertcat(*[ca.if_else(on, c, i) for c, i in zip(section, IDENTITY, strict=True)])


def biquad_step(coeffs: ca.SX, state: ca.SX, x):
    """One transposed-direct-form-II step: returns ``(y, state_next)``."""
    b0, b1, b2, a1, a2 = (coeffs[i] for i in range(BIQUAD))
    y = b0 * x + state[0]
    s1 = b1 * x - a1 * y + state[1]
    s2 = b2 * x - a2 * y
    return y, ca.vertcat(s1, s2)


def biquad_steady_state(coeffs: ca.SX, x) -> ca.SX:
    """The state of a unit-DC-gain biquad resting at constant input ``x`` (output ``x``)."""
    b0, b2, a2 = coeffs[0], coeffs[2], coeffs[4]
    return ca.vertcat((1.0 - b0) * x, (b2 - a2) * x)


def biquad_step_from(coeffs: ca.SX, stored: ca.SX, x, going, rest) -> tuple[ca.SX, ca.SX]:
    """One :func:`biquad_step` of ``x`` from its ``stored`` state while ``going``, else from
    ``rest(coeffs, x)`` (the section resting at ``x``: :func:`biquad_steady_state` or
    :func:`highpass_steady_state`); returns ``(y, state_next)``."""
    return biquad_step(coeffs, ca.if_else(going, stored, rest(coeffs, x)), x)


def cascade_step(sections: ca.SX, states: ca.SX, x):
    """Run ``x`` through a cascade of biquads; returns ``(y, states_next)``."""
    count = sections.numel() // BIQUAD
    y = x
    out = []
    for i in range(count):
        y, s = biquad_step(sections[i * BIQUAD : (i + 1) * BIQUAD], states[2 * i : 2 * i + 2], y)
        out.append(s)
    return y, ca.vertcat(*out)


def cascade_steady_state(sections: ca.SX, x) -> ca.SX:
    """States of a unit-DC-gain cascade resting at constant input ``x``."""
    count = sections.numel() // BIQUAD
    return ca.vertcat(
        *[biquad_steady_state(sections[i * BIQUAD : (i + 1) * BIQUAD], x) for i in range(count)]
    )


def running_average(old, value, h: float, time: float):
    """One step ``h`` of a first-order running average over ``time`` (s): ``old`` moved
    ``h / time`` of the way to ``value``."""
    return old + (h / time) * (value - old)


def nine_point_causal(window: list, h: float):
    """Derivative at the window's centre from nine samples, oldest first (4-sample delay)."""
    return sum(w * v for w, v in zip(NINE_POINT, window, strict=True) if w != 0.0) / h



def first_order_lag(tau, fs) -> ca.SX:
    """The first-order lag ``1 / (τ s + 1)`` as a biquad (bilinear, so its DC group delay is
    exactly ``τ``); identity when ``τ`` is not positive (the option is off)."""
    return _identity_unless(tau > 0, _first_order_lowpass(1.0 / ca.fmax(tau, 1e-12), fs))


def _identity_unless(on, section: list) -> ca.SX:
    """``section``'s coefficients where ``on``, the identity's elsewhere."""
    return ca.vertcat(*[ca.if_else(on, c, i) for c, i in zip(section, IDENTITY, strict=True)])


def first_order_allpass(tau, fs) -> ca.SX:
    """The all-pass ``(1 − τ s/2) / (1 + τ s/2)`` (the first-order Padé form of a delay ``τ``):
    gain 1 at every frequency, DC group delay exactly ``τ`` (bilinear); identity when ``τ`` is not
    positive."""
    return _identity_unless(tau > 0, _bilinear_first_order((1.0, -0.5 * tau), (1.0, 0.5 * tau),
                                                           fs))


def lag_undone_allpass(tau, gain_max, fs) -> ca.SX:
    """``(1 + τ s)(1 − τ s/2) / ((1 + τ s/gain_max)(1 + τ s/2))``: the first-order lag
    ``1/(1 + τ s)`` undone (its lead's gain held to ``gain_max`` at high frequency), then the
    all-pass delay of :func:`first_order_allpass`; a signal that passed the lag leaves it as if it
    had passed the all-pass alone, below the lead's limit. Identity when ``τ`` is not positive."""
    g = ca.fmax(gain_max, 1.0)
    num = (1.0, 0.5 * tau, -0.5 * tau * tau)
    den = (1.0, tau * (1.0 / g + 0.5), 0.5 * tau * tau / g)
    return _identity_unless(tau > 0, bilinear_second_order(num, den, fs))
