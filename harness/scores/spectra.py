"""Amplitude spectra and band scores of a whole record (harness/README.md, Scores; paper §V).

The amplitude spectrum is the single-sided amplitude of the whole record (``harness/README.md``,
*Scores*): ``A[0] = |X_0|/N``, ``A[k] = 2|X_k|/N`` for ``0 < k < N/2`` (and ``|X_{N/2}|/N`` at
Nyquist for even N), the physical amplitude of each bin's sinusoid with the DC counted once.
A band ``[lo, hi]`` holds the bins with ``lo <= f_k <= hi`` (both edges included, as the
paper's ``f_k ∈ [0, 6]``).

The paper does not say how it reads its spectra, so the band ratio R is a table of named
readings (:func:`band_ratio_readings`): ``R`` (the amplitude spectrum above, DC kept: the
headline), ``R_mean_removed`` (both signals mean-removed) and ``R_raw`` (plain ``|FFT|``, DC
kept, so the DC bin weighs twice what it does in ``R``). A ratio in a band the conditioning
has attenuated (2–3 Hz after a 1 Hz low-pass) compares leftovers that leakage from the strong
low-frequency content can swamp, so :func:`windowed_band_ratio` reads it on linearly detrended,
Hann-windowed signals.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import fft as sp_fft
from scipy import signal

#: The paper's bands (Hz): the ratio band, the "high" band of Fig. 5 and the human resonance.
RATIO_BAND = (0.0, 6.0)
HIGH_BAND = (2.0, 3.0)
RESONANCE_BAND = (4.0, 5.0)

Band = tuple[float, float]
Scaling = Literal["amplitude", "fft"]


def filtered_per_bin(x: np.ndarray, fs: float, response: Callable[[np.ndarray], np.ndarray],
                     pad_s: float) -> np.ndarray:
    """``x`` (a record, or records as columns) through the frequency response ``response(f)``
    applied exactly at each bin of the record's FFT, zero-padded by ``pad_s`` seconds so that
    the response's tail does not wrap onto the record's start; at an even length the Nyquist
    bin keeps the response's real part (the output stays real)."""
    n = x.shape[0]
    length = sp_fft.next_fast_len(n + int(np.ceil(pad_s * fs)), real=True)
    H = response(sp_fft.rfftfreq(length, 1.0 / fs))
    if length % 2 == 0:
        H[-1] = H[-1].real
    shape = (-1,) + (1,) * (x.ndim - 1)
    X = sp_fft.rfft(x, length, axis=0)
    return sp_fft.irfft(X * H.reshape(shape), length, axis=0)[:n]


@dataclass(frozen=True)
class Spectrum:
    """Single-sided spectrum: bin frequencies ``f`` (Hz) and amplitudes ``A``."""

    f: np.ndarray
    A: np.ndarray


def _signal(x: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1 or arr.size < 2:
        raise ValueError(f"{name}: expected a 1-D record of at least 2 samples, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite samples")
    return arr


def amplitude_spectrum(
    x: np.ndarray,
    dt: float,
    *,
    remove_mean: bool = False,
    scaling: Scaling = "amplitude",
) -> Spectrum:
    """Single-sided amplitude spectrum of the whole record (module notes).

    Parameters
    ----------
    x : (N,) samples.
    dt : sampling period (s).
    remove_mean : subtract the record's mean first (empties the DC bin).
    scaling : ``"amplitude"`` (default): each bin's sinusoid amplitude in the signal's unit,
        ``2|X_k|/N`` with ``|X_0|/N`` at DC (and at Nyquist for even N); ``"fft"``: plain
        ``|X_k|`` of ``numpy.fft.rfft``.

    Returns
    -------
    Spectrum with ``f = k/(N dt)``, ``k = 0 … ⌊N/2⌋``.
    """
    x = _signal(x, "x")
    if remove_mean:
        x = x - x.mean()
    A = np.abs(np.fft.rfft(x))
    if scaling == "amplitude":
        A = A * (2.0 / x.size)
        A[0] /= 2.0
        if x.size % 2 == 0:
            A[-1] /= 2.0
    elif scaling != "fft":
        raise ValueError(f"scaling: expected 'amplitude' or 'fft', got {scaling!r}")
    return Spectrum(np.fft.rfftfreq(x.size, dt), A)


def windowed_spectrum(x: np.ndarray, dt: float) -> Spectrum:
    """``|FFT|`` of the linearly detrended record times a (periodic) Hann window."""
    x = _signal(x, "x")
    window = signal.windows.hann(x.size, sym=False)
    return Spectrum(np.fft.rfftfreq(x.size, dt),
                    np.abs(np.fft.rfft(signal.detrend(x, type="linear") * window)))


def band_mask(f: np.ndarray, band: Band) -> np.ndarray:
    """Bins with ``band[0] <= f_k <= band[1]``."""
    lo, hi = band
    if not 0.0 <= lo <= hi:
        raise ValueError(f"band: expected 0 <= lo <= hi, got {band}")
    return (f >= lo) & (f <= hi)


def band_sum(spectrum: Spectrum, band: Band) -> float:
    """``Σ_{f_k ∈ band} A[k]``."""
    return float(spectrum.A[band_mask(spectrum.f, band)].sum())


def without_band(spectrum: Spectrum, band: Band) -> Spectrum:
    """The spectrum with the bins of ``band`` set to zero (the paper's "band removed")."""
    A = spectrum.A.copy()
    A[band_mask(spectrum.f, band)] = 0.0
    return Spectrum(spectrum.f, A)


def _ratio(num: float, den: float, what: str) -> float:
    if den <= 0.0:
        raise ValueError(f"{what}: the reference spectrum has no amplitude in the band")
    return num / den


def _pair(x_num: np.ndarray, x_den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, b = _signal(x_num, "x_num"), _signal(x_den, "x_den")
    if a.size != b.size:
        raise ValueError(f"band ratio: records differ in length ({a.size} vs {b.size} samples)")
    return a, b


def band_ratio(
    x_num: np.ndarray,
    x_den: np.ndarray,
    dt: float,
    band: Band = RATIO_BAND,
    *,
    remove_mean: bool = False,
    scaling: Scaling = "amplitude",
) -> float:
    """Band ratio ``R = Σ_band A_num[k] / Σ_band A_den[k]`` (paper §V; harness/README.md, Scores).

    With ``x_num = tau_ex1`` and ``x_den = tau1`` over 0–6 Hz and the defaults this is the
    headline reading ``R`` (single-sided amplitude, DC kept).
    """
    a, b = _pair(x_num, x_den)
    A = amplitude_spectrum(a, dt, remove_mean=remove_mean, scaling=scaling)
    B = amplitude_spectrum(b, dt, remove_mean=remove_mean, scaling=scaling)
    return _ratio(band_sum(A, band), band_sum(B, band), "band ratio")


#: The named readings of R (module notes): (remove_mean, scaling) per name.
R_READINGS: dict[str, tuple[bool, Scaling]] = {
    "R": (False, "amplitude"),
    "R_mean_removed": (True, "amplitude"),
    "R_raw": (False, "fft"),
}


def band_ratio_readings(
    x_num: np.ndarray, x_den: np.ndarray, dt: float, band: Band = RATIO_BAND
) -> dict[str, float]:
    """Every named reading of the band ratio (:data:`R_READINGS`), by name."""
    return {name: band_ratio(x_num, x_den, dt, band, remove_mean=mean, scaling=scaling)
            for name, (mean, scaling) in R_READINGS.items()}


def windowed_band_ratio(
    x_num: np.ndarray, x_den: np.ndarray, dt: float, band: Band = HIGH_BAND
) -> float:
    """``Σ_band W_num[k] / Σ_band W_den[k]`` of detrended, Hann-windowed spectra
    (:func:`windowed_spectrum`): the 2–3 Hz ratio of harness/README.md, Scores."""
    a, b = _pair(x_num, x_den)
    return _ratio(band_sum(windowed_spectrum(a, dt), band),
                  band_sum(windowed_spectrum(b, dt), band), "windowed band ratio")


def band_removed_ratio(
    x: np.ndarray,
    dt: float,
    band: Band = RATIO_BAND,
    removed: Band = RESONANCE_BAND,
) -> float:
    """``Σ_band A'[k] / Σ_band A[k]`` with ``A'`` = ``A`` with the ``removed`` bins zeroed.

    With ``x = tau1`` this is the paper's "R with the 4–5 Hz band removed" (its value is in
    :data:`harness.report.study.STUDY`): how much of tau1's 0–6 Hz content a conventional
    4–5 Hz band separation takes away.
    """
    a = amplitude_spectrum(_signal(x, "x"), dt)
    return _ratio(band_sum(without_band(a, removed), band), band_sum(a, band), "band-removed ratio")


def ratio_to_band_removed(
    x_num: np.ndarray,
    x_den: np.ndarray,
    dt: float,
    band: Band = RATIO_BAND,
    removed: Band = RESONANCE_BAND,
) -> float:
    """``Σ_band A_num[k] / Σ_band A'_den[k]``, ``A'_den`` with the ``removed`` bins zeroed.

    The other reading of the paper's sentence: tau_ex1 against the band-stopped tau1.
    """
    a, b = _pair(x_num, x_den)
    A, B = amplitude_spectrum(a, dt), amplitude_spectrum(b, dt)
    return _ratio(band_sum(A, band), band_sum(without_band(B, removed), band), "ratio")


@dataclass(frozen=True)
class BandContent:
    """A signal's content in a band: ``band_sum`` (Σ A over the band, amplitude spectrum of
    the mean-removed record) and ``share`` of the total band's sum."""

    band_sum: float
    share: float


def band_content(
    x: np.ndarray,
    dt: float,
    band: Band = RESONANCE_BAND,
    total: Band = RATIO_BAND,
) -> BandContent:
    """The 4–5 Hz content of a seat command (harness/README.md, Scores): band sum and share of
    0–6 Hz."""
    a = amplitude_spectrum(_signal(x, "x"), dt, remove_mean=True)
    inside = band_sum(a, band)
    whole = band_sum(a, total)
    return BandContent(inside, inside / whole if whole > 0.0 else float("nan"))


def content_ratio(
    x: np.ndarray, naive: np.ndarray, dt: float, band: Band = RESONANCE_BAND
) -> float:
    """``Σ_band A_x / Σ_band A_naive``: a command's band content relative to the naive
    reproduction's (harness/README.md, Scores)."""
    return band_ratio(x, naive, dt, band, remove_mean=True)
