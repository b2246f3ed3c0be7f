"""The filters that bring the joint signals to the bucket force's instant (models/README.md §4.2):
the all-pass delay and the force's lag undone, each against its analog form at the bilinear
transform's warped frequency (exact, not a fit) and against scipy's own transform."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from models.conditioning.online import (
    IDENTITY,
    first_order_allpass,
    first_order_lag,
    lag_undone_allpass,
)

FS = 200.0
#: Digital frequencies up to just below Nyquist (Hz).
FREQUENCIES = np.linspace(0.05, 99.0, 400)
LEAD_MAX = 8.0


def _response(coeffs, f_hz: np.ndarray) -> np.ndarray:
    c = np.array(coeffs, dtype=float).ravel()
    _, h = signal.freqz(c[:3], [1.0, c[3], c[4]], worN=f_hz, fs=FS)
    return h


def _warped(f_hz: np.ndarray) -> np.ndarray:
    """The analog ``s`` that the bilinear transform maps to each digital frequency."""
    return 1j * 2.0 * FS * np.tan(np.pi * f_hz / FS)


@pytest.mark.parametrize("tau", [0.005, 0.01, 0.03, 0.05, 0.2])
def test_the_allpass_keeps_every_frequency_s_size_and_is_tau_late_at_dc(tau):
    coeffs = first_order_allpass(tau, FS)
    h = _response(coeffs, FREQUENCIES)
    s = _warped(FREQUENCIES)
    np.testing.assert_allclose(h, (1.0 - 0.5 * tau * s) / (1.0 + 0.5 * tau * s), rtol=1e-12)
    np.testing.assert_allclose(np.abs(h), 1.0, rtol=1e-12)
    b, a = signal.bilinear([-0.5 * tau, 1.0], [0.5 * tau, 1.0], fs=FS)
    b, a = (np.r_[np.zeros(2 - len(x)), x] for x in (b, a))  # scipy drops a leading zero
    np.testing.assert_allclose(np.array(coeffs).ravel()[[0, 1, 3]], [b[0], b[1], a[1]],
                               rtol=1e-12, atol=1e-15)
    _, delay = signal.group_delay((b, a), w=[1e-4], fs=FS)
    assert delay[0] / FS == pytest.approx(tau, rel=1e-6)


@pytest.mark.parametrize("tau", [0.005, 0.01, 0.03, 0.05, 0.2])
def test_the_undone_lag_after_the_lag_is_the_allpass_but_for_the_lead_s_limit(tau):
    """Lag, then the lag undone: the all-pass times ``1/(1 + τ s/8)``, exactly (warped); so
    within 1 % in size and 0.02 rad in phase of the all-pass below a sixtieth of the limit's
    corner ``8/(2π τ)``, and never more than 8 times the input anywhere."""
    undone = _response(lag_undone_allpass(tau, LEAD_MAX, FS), FREQUENCIES)
    lagged = _response(first_order_lag(tau, FS), FREQUENCIES)
    allpass = _response(first_order_allpass(tau, FS), FREQUENCIES)
    s = _warped(FREQUENCIES)
    np.testing.assert_allclose(undone * lagged * (1.0 + tau * s / LEAD_MAX), allpass,
                               rtol=1e-9)
    assert np.max(np.abs(undone)) <= LEAD_MAX * (1.0 + 1e-12)
    limit_hz = LEAD_MAX / (2.0 * np.pi * tau)
    low = limit_hz / 60.0 > FREQUENCIES
    if np.any(low):
        ratio = undone[low] * lagged[low] / allpass[low]
        assert np.max(np.abs(np.abs(ratio) - 1.0)) < 0.01
        assert np.max(np.abs(np.angle(ratio))) < 0.02


def test_without_a_lag_both_are_the_identity():
    for coeffs in (first_order_allpass(0.0, FS), lag_undone_allpass(0.0, LEAD_MAX, FS)):
        assert tuple(np.array(coeffs, dtype=float).ravel()) == IDENTITY
