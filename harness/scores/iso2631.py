"""ISO 2631-1:1997 frequency weightings and the whole-body vibration values
(harness/README.md, Scores).

The weightings are built from the standard's analog definitions (ISO 2631-1:1997, Annex A,
Table A.2): band limiting high-pass ``H_h`` (f1, Q1 = 1/√2) and low-pass ``H_l`` (f2, Q1),
a-v transition ``H_t`` (f3, f4, Q4) and upward step ``H_s`` (f5, Q5, f6, Q6)::

    H_h = s² / (s² + ω1 s/Q1 + ω1²)            H_l = 1 / (1 + s/(Q1 ω2) + s²/ω2²)
    H_t = (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)
    H_s = (1 + s/(Q5 ω5) + s²/ω5²) / (1 + s/(Q6 ω6) + s²/ω6²) · ω5²/ω6²

Discretisation at 200 Hz. The upper band limit f2 = 100 Hz *is* the Nyquist frequency, so a
bilinear transform cannot place it (pre-warping sends it to infinity), and the bilinear
frequency warp also bends the 1/f slope of ``H_t`` near Nyquist (−7.7 dB at 80 Hz for W_k).
Two discretisations are provided:

* :func:`weighted` (used by every score): the analog response applied exactly in the
  frequency domain. A sampled record stands for a band-limited signal; the analog filter acting
  on it multiplies each bin ``f_k < f_s/2`` by ``H(j2πf_k)`` — magnitude *and* phase exact,
  including ``H_l``'s −3 dB at 100 Hz. The record is zero-padded by ``pad_s`` (default 20 s)
  so the circular convolution equals the linear one: the slowest pole (W_k, W_d, W_e: the
  0.4 Hz high-pass, decay rate ω1/(2Q1) = 1.78 s⁻¹) leaves a tail below e^(−1.78·20) ≈ 4e−16
  of the impulse response's peak. At the Nyquist bin the real part of ``H`` is used (a real
  signal's Nyquist bin is real).
* :func:`weighting_sos` (causal, for streaming use): second-order sections — ``H_h`` and
  ``H_s`` by the bilinear transform pre-warped at f1 and f6 (flat near Nyquist, so the warp
  costs < 0.01 dB), ``H_t`` and ``H_l`` as magnitude-matched biquads (poles by impulse
  invariance ``z = e^{sT}``, numerator fitted to the analog magnitude at 0 Hz, a matching
  frequency and Nyquist; Vicanek, "Matched second order digital filters", 2016). Its magnitude
  error against the analog definition is at most about 1.5 dB at 80 Hz (under 0.1 dB below
  20 Hz), within ISO 8041's tolerance; its phase is not the analog phase near Nyquist.

Values: r.m.s. (ISO 2631-1 Eq. 1), running r.m.s. with linear integration over τ = 1 s
(Eq. 2), MTVV (Eq. 3), VDV (Eq. 5) and the crest factor (6.2.1). The pitch comfort factor
0.40 m/rad (Table 1 / 8.2.2: seated, rotational r_y on the supporting seat surface) turns a
weighted angular acceleration (rad/s²) into its comfort-equivalent value (m/s²).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from harness.scores.spectra import filtered_per_bin

#: Pitch (r_y) comfort multiplying factor, seated, ISO 2631-1:1997 8.2.2 (m/rad).
PITCH_COMFORT_FACTOR = 0.40
#: Running r.m.s. integration time for MTVV (s), ISO 2631-1:1997 6.3.1.
RUNNING_RMS_TAU = 1.0
_Q1 = 1.0 / np.sqrt(2.0)


@dataclass(frozen=True)
class Weighting:
    """Parameters of one ISO 2631-1 weighting (Annex A, Table A.2); ``f5 = None``: no step."""

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    Q4: float
    f5: float | None = None
    Q5: float | None = None
    f6: float | None = None
    Q6: float | None = None


#: The weightings used here (ISO 2631-1:1997 Table A.2).
WEIGHTINGS = {
    "Wk": Weighting("Wk", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": Weighting("Wd", 0.4, 100.0, 2.0, 2.0, 0.63),
    "We": Weighting("We", 0.4, 100.0, 1.0, 1.0, 0.63),
}


def _weighting(name: str) -> Weighting:
    try:
        return WEIGHTINGS[name]
    except KeyError:
        raise ValueError(
            f"weighting: expected one of {', '.join(WEIGHTINGS)}, got {name!r}"
        ) from None


def analog_sections(name: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """The weighting's factors as analog ``(b, a)`` polynomials in s (descending powers):
    high-pass, low-pass, a-v transition and, if any, the upward step."""
    w = _weighting(name)
    om = 2.0 * np.pi
    w1, w2, w3, w4 = om * w.f1, om * w.f2, om * w.f3, om * w.f4
    out = [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / _Q1, w1**2])),
        (np.array([0.0, 0.0, w2**2]), np.array([1.0, w2 / _Q1, w2**2])),
        (np.array([0.0, w4**2 / w3, w4**2]), np.array([1.0, w4 / w.Q4, w4**2])),
    ]
    if w.f5 is not None and w.f6 is not None and w.Q5 is not None and w.Q6 is not None:
        w5, w6 = om * w.f5, om * w.f6
        # numerator and denominator multiplied through by ω6²; the ω5²/ω6² gain cancels ω5²
        out.append((np.array([1.0, w5 / w.Q5, w5**2]), np.array([1.0, w6 / w.Q6, w6**2])))
    return out


def weighting_response(name: str, f: np.ndarray) -> np.ndarray:
    """Complex analog response ``H(j2πf)`` of weighting ``name`` (ISO 2631-1 Annex A)."""
    s = 2j * np.pi * np.asarray(f, dtype=float)
    H = np.ones_like(s)
    for b, a in analog_sections(name):
        H = H * np.polyval(b, s) / np.polyval(a, s)
    return H


def weighted(x: np.ndarray, fs: float, name: str = "We", pad_s: float = 20.0) -> np.ndarray:
    """The weighted signal: the analog weighting applied exactly per bin (module notes)."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 2 or not np.all(np.isfinite(x)):
        raise ValueError(f"weighted: expected a finite 1-D record, got shape {x.shape}")
    return filtered_per_bin(x, fs, lambda f: weighting_response(name, f), pad_s)


def _bilinear_prewarped(
    b: np.ndarray, a: np.ndarray, fs: float, f_warp: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear transform with the analog frequency ``f_warp`` mapped onto itself."""
    c = 2.0 * np.pi * f_warp / np.tan(np.pi * f_warp / fs)
    return signal.bilinear(b, a, c / 2.0)


def _magnitude_matched(
    b: np.ndarray, a: np.ndarray, fs: float, f_match: float
) -> tuple[np.ndarray, np.ndarray]:
    """Biquad with impulse-invariant poles and a numerator matching |H| at 0, f_match, fs/2.

    With ``φ0 = cos²(ω/2)``, ``φ1 = sin²(ω/2)``, ``φ2 = 4φ0φ1`` a numerator
    ``B(z) = b0 + b1 z⁻¹ + b2 z⁻²`` has ``|B|² = B0 φ0 + B1 φ1 + B2 φ2`` with
    ``B0 = (b0+b1+b2)²``, ``B1 = (b0−b1+b2)²``, ``B2 = −4 b0 b2``: linear in (B0, B1, B2), so
    three magnitude conditions fix them, and the minimum-phase root gives (b0, b1, b2).
    """
    T = 1.0 / fs
    den = np.real(np.poly(np.exp(np.roots(a) * T)))
    freqs = np.array([0.0, f_match, fs / 2.0])
    om = 2.0 * np.pi * freqs / fs
    phi0, phi1 = np.cos(om / 2.0) ** 2, np.sin(om / 2.0) ** 2
    zinv = np.exp(-1j * om)
    den_mag2 = np.abs(den[0] + den[1] * zinv + den[2] * zinv**2) ** 2
    s = 2j * np.pi * freqs
    target = np.abs(np.polyval(b, s) / np.polyval(a, s)) ** 2 * den_mag2
    B0, B1, B2 = np.linalg.solve(np.stack([phi0, phi1, 4.0 * phi0 * phi1], axis=1), target)
    W, V = np.sqrt(max(B0, 0.0)), np.sqrt(max(B1, 0.0))
    total, product = (W + V) / 2.0, -B2 / 4.0
    root = np.sqrt(max(total**2 - 4.0 * product, 0.0))
    return np.array([(total + root) / 2.0, (W - V) / 2.0, (total - root) / 2.0]), den


def weighting_sos(name: str, fs: float) -> np.ndarray:
    """Causal second-order sections approximating weighting ``name`` at ``fs`` (module notes).

    Needs ``fs >= 2·f2`` (200 Hz for these weightings): the low-pass is matched at Nyquist.
    """
    w = _weighting(name)
    if fs < 2.0 * w.f2 * (1.0 - 1e-12):
        raise ValueError(f"weighting_sos: expected fs >= {2 * w.f2} Hz, got {fs}")
    hp, lp, transition, *step = analog_sections(name)
    rows = [
        _bilinear_prewarped(*hp, fs, w.f1),
        _magnitude_matched(*lp, fs, w.f2 / 2.0),
        _magnitude_matched(*transition, fs, w.f4),
    ]
    if step and w.f6 is not None:
        rows.append(_bilinear_prewarped(*step[0], fs, w.f6))
    return np.array([np.r_[bd / ad[0], ad / ad[0]] for bd, ad in rows])


def rms(x: np.ndarray) -> float:
    """r.m.s. of a (weighted) record, ISO 2631-1 Eq. (1)."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x**2)))


def running_rms(x: np.ndarray, fs: float, tau: float = RUNNING_RMS_TAU) -> np.ndarray:
    """Running r.m.s., linear integration over the last ``tau`` s, ISO 2631-1 Eq. (2).

    ``a_w(t0) = [1/τ ∫_{t0−τ}^{t0} a_w²(t) dt]^½`` by the rectangle rule on whole windows of
    ``round(τ fs)`` samples; element ``i`` ends at sample ``i + window − 1`` (so the output has
    ``N − window + 1`` values; empty when the record is shorter than ``tau``).
    """
    x = np.asarray(x, dtype=float)
    window = round(tau * fs)
    if window < 1:
        raise ValueError(f"running_rms: tau·fs must be at least 1 sample, got {tau * fs}")
    csum = np.concatenate([[0.0], np.cumsum(x**2)])
    energy = np.maximum(csum[window:] - csum[:-window], 0.0)
    return np.sqrt(energy / window)


def mtvv(x: np.ndarray, fs: float, tau: float = RUNNING_RMS_TAU) -> float:
    """Maximum transient vibration value: max of the running r.m.s., ISO 2631-1 Eq. (3)."""
    values = running_rms(x, fs, tau)
    return float(values.max()) if values.size else float("nan")


def vdv(x: np.ndarray, fs: float) -> float:
    """Fourth-power vibration dose value ``[∫ a_w⁴ dt]^¼`` (rectangle rule), Eq. (5)."""
    x = np.asarray(x, dtype=float)
    return float((np.sum(x**4) / fs) ** 0.25)


def crest_factor(x: np.ndarray) -> float:
    """Peak |a_w| over r.m.s., ISO 2631-1 6.2.1."""
    x = np.asarray(x, dtype=float)
    value = rms(x)
    return float(np.max(np.abs(x)) / value) if value > 0.0 else float("nan")


@dataclass(frozen=True)
class VibrationValues:
    """Whole-record values of a weighted rotational acceleration; ``*_comfort`` are multiplied
    by the comfort factor (m/s², m/s^1.75), the others in rad/s² and rad/s^1.75."""

    rms: float
    vdv: float
    mtvv: float
    crest_factor: float
    rms_comfort: float
    vdv_comfort: float
    mtvv_comfort: float


def pitch_vibration(
    alpha: np.ndarray, fs: float, factor: float = PITCH_COMFORT_FACTOR
) -> VibrationValues:
    """W_e-weighted values of a seat pitch acceleration (rad/s²), harness/README.md, Scores."""
    a_w = weighted(alpha, fs, "We")
    r, v, m = rms(a_w), vdv(a_w, fs), mtvv(a_w, fs)
    return VibrationValues(r, v, m, crest_factor(a_w), factor * r, factor * v, factor * m)
