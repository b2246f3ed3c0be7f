"""SalientSeat's online conditioning, rebuilt from scipy for the tests to compare against.

The unit sizes a Butterworth low-pass with ``buttord`` (3 dB ripple at the pass corner, 25 dB at
the stop corner), runs it forward from rest at the first sample, and puts every signal on the
common time base 8 samples later (the two 4-sample stencil delays; models/README.md §4). Here
the same three steps come from scipy's design and filter, not from the unit's CasADi code.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

FS = 200.0
#: Samples from the newest input to the common time base (two nine-point stencils' centres).
COMMON_DELAY = 8


def online_design(pass_hz: float, stop_hz: float, fs: float = FS) -> np.ndarray:
    """scipy's buttord-sized Butterworth low-pass, as second-order sections."""
    order, corner = signal.buttord(pass_hz, stop_hz, 3.0, 25.0, fs=fs)
    return signal.butter(order, corner, output="sos", fs=fs)


def causal_conditioned(x: np.ndarray, pass_hz: float, stop_hz: float,
                       fs: float = FS) -> np.ndarray:
    """A record (or records as columns) through the unit's conditioning: the low-pass forward
    from rest at the first sample, then :data:`COMMON_DELAY` samples of delay."""
    x = np.asarray(x, dtype=float)
    sos = online_design(pass_hz, stop_hz, fs)
    rest = signal.sosfilt_zi(sos).reshape(sos.shape[0], 2, *([1] * (x.ndim - 1))) * x[0]
    y, _ = signal.sosfilt(sos, x, axis=0, zi=rest)
    return np.concatenate([np.repeat(y[:1], COMMON_DELAY, axis=0), y[:-COMMON_DELAY]])
