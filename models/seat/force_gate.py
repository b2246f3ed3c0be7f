"""How far the post low-pass opens: the bucket force's content above its estimate's noise
(models/README.md §4.6).

A fixed low-pass after the coupled path trades one digging scenario for another. The force
estimate's noise rings the model's boom and arm modes (4–7 Hz), which a low-pass removes; but in
a hard dig or a landing the soil's own force moves the seat there too, and the same low-pass
takes that away. What tells the two apart is the force itself: its content over
:data:`BAND_LOW_HZ`–:data:`BAND_HIGH_HZ` against what the estimate's told noise ``F_noise``
(r.m.s. per component) puts there.

- Each component of the (checked, not yet conditioned) force passes the band-pass biquad of that
  band; each square is averaged over :data:`AVERAGING_TIME` (first order), and their sum is
  the band's power.
- White noise of variance ``σ²`` per sample gives it ``2 σ² G`` on average, ``G`` the band-pass's
  noise gain (the sum of its impulse response's squares). A master whose communication step
  spans ``m`` internal steps holds each sample ``m`` times: its noise in the band is then about
  ``m`` times larger, and ``m`` scales what is expected.
- With ``F_noise_measured`` the unit measures ``σ²`` itself, per component, as it measures the
  IMU's (:func:`models.seat.imu_noise.updated_variance`: the second difference of three
  consecutive new good samples, over 10 s, a spike limited to five of its standard
  deviations, the hold's ``m`` included); the soil's own force adds little there (a 10 s
  window of the shipped scenarios' forces reads 230–310 N for the plant's 250 N). Until
  :data:`MEASURE_WARMUP` such samples are in it expects the told ``F_noise`` (none told: the
  low-pass as set).
- The signal-to-noise ratio is the average's excess over that, ``snr = max(P/(2 m σ² G) − 1,
  0)``, and the low-pass's complement passes with the share ``snr/(snr + HALF_OPEN)``: a
  Wiener gain that opens half where the force's content in the band is ``HALF_OPEN`` times its
  noise's.

The seat path's output is then ``low + share (x − low)``, ``x`` the selected acceleration
before the low-pass and ``low`` after it: the low-pass as set where the force is noise, none
where the soil's force dominates its band.

**Each component on its own.** The same test on one component's band power against its own
noise (``m σ² G``, its own measured ``σ²``) gives that component's share, with which the
component's own low-pass (``F_lowpass_x_hz``, ``F_lowpass_y_hz``) opens on the seat command's
path, before the model: in fine grading the drag's horizontal component is smooth, and its
estimate's noise is most of what it puts in the band, while the vertical one carries the
soil's fast content (models/README.md §4.7).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.conditioning.online import (
    bilinear_second_order,
    biquad_step,
    highpass_steady_state,
    running_average,
)
from models.seat import imu_noise
from models.vector_layout import VectorLayout

#: The band (Hz) where the force estimate's noise rings the attachment's modes.
BAND_LOW_HZ = 4.0
BAND_HIGH_HZ = 10.0
#: Averaging time (s) of the band's power.
AVERAGING_TIME = 0.5
#: The signal-to-noise ratio at which the complement passes half.
HALF_OPEN = 2.0
#: The noise gain's impulse response is summed over this many samples (its poles' radius is
#: 0.91 at 200 Hz: the squares left after them are below 1e-300).
NOISE_GAIN_SAMPLES = 4000
#: Samples the measured noise has counted (1 s of new samples every 5 ms) before it replaces
#: the told one.
MEASURE_WARMUP = 200


def state_layout() -> VectorLayout:
    """The gate's state: each component's band-pass (2 each) and averaged band power, the
    internal steps per communication step of the last new sample; for the measured noise each
    component's last two new samples (2 each) and variance, their count, and the good new
    samples in a row (up to 2)."""
    layout = VectorLayout()
    layout.add("band", 2 * 2)
    layout.add("average", 2)
    layout.add("steps")
    layout.add("kept", 2 * 2)
    layout.add("variance", 2)
    layout.add("count")
    layout.add("run")
    return layout


STATE_SIZE = state_layout().size


@dataclass(frozen=True)
class Shares:
    """How far the low-passes open on one step (module docstring)."""

    post: ca.SX
    """The post low-pass's: both components' band power against their noise."""
    components: tuple[ca.SX, ca.SX]
    """Each force component's own low-pass's: its band power against its own noise."""
    state: ca.SX
    """The gate's next state."""


def band_coefficients(fs: float) -> np.ndarray:
    """The band-pass biquad ``(Ω2 − Ω1) s / (s² + (Ω2 − Ω1) s + Ω1 Ω2)`` (edges pre-warped,
    bilinear transform): gain 1 at ``√(Ω1 Ω2)``, half power at the two edges."""
    k = 2.0 * fs
    w1 = k * np.tan(np.pi * BAND_LOW_HZ / fs)
    w2 = k * np.tan(np.pi * BAND_HIGH_HZ / fs)
    bw = w2 - w1
    return np.array(bilinear_second_order((0.0, bw, 0.0), (w1 * w2, bw, 1.0), fs), dtype=float)


def noise_gain(coeffs: np.ndarray) -> float:
    """``Σ h[n]²`` of the biquad ``coeffs`` (``b0, b1, b2, a1, a2``): the output's variance per
    unit variance of white input."""
    b0, b1, b2, a1, a2 = (float(v) for v in coeffs)
    total, s1, s2 = 0.0, 0.0, 0.0
    for k in range(NOISE_GAIN_SAMPLES):
        x = 1.0 if k == 0 else 0.0
        y = b0 * x + s1
        s1, s2 = b1 * x - a1 * y + s2, b2 * x - a2 * y
        total += y * y
    return total


def open_shares(force: list, good, state: ca.SX, started, told, measured, spacing, held,
                h: float) -> Shares:
    """The shares of the low-passes' complements to pass on this step (module docstring),
    and the next state. ``force``: the two checked components (N), ``good``: this sample's
    inputs are all good; ``told``: ``F_noise`` (N, r.m.s. per component; 0 = none told);
    ``measured``: ``F_noise_measured``; ``spacing``: internal steps since the last new sample,
    which on a new sample (``held`` 0) is the length of the communication step that ends
    there. At the first sample the band-passes rest at that sample (output 0)."""
    band = band_coefficients(1.0 / h)
    coeffs, gain = ca.DM(band), noise_gain(band)
    layout = state_layout()
    S = layout.view(state)
    following, averages = [], []
    for i, f in enumerate(force):
        rest = highpass_steady_state(coeffs, f)
        y, s = biquad_step(coeffs, ca.if_else(started, S["band"][2 * i : 2 * i + 2], rest), f)
        following.append(s)
        averages.append(running_average(ca.if_else(started, S["average"][i], 0.0), y * y, h,
                                        AVERAGING_TIME))
    steps = ca.if_else(ca.logic_and(started, held), S["steps"], spacing)

    fresh = ca.logic_not(held)
    run = ca.if_else(started, S["run"], 0.0)
    usable = ca.logic_and(ca.logic_and(started, fresh), ca.logic_and(good, run >= 2))
    count = ca.if_else(started, S["count"], 0.0)
    variances, kept_next, counted = [], [], count
    for i, f in enumerate(force):
        kept = ca.if_else(started, S["kept"][2 * i : 2 * i + 2], ca.vertcat(f, f))
        variance = ca.if_else(started, S["variance"][i], 0.0)
        second = imu_noise.second_difference(f, kept)
        variance, counted = imu_noise.updated_variance(variance, count, second, usable, spacing,
                                                       h)
        variances.append(variance)
        kept_next.append(ca.if_else(ca.logic_and(fresh, good), ca.vertcat(f, kept[0]), kept))
    run_next = ca.if_else(held, run, ca.if_else(good, ca.fmin(run + 1.0, 2.0), 0.0))
    ready = ca.logic_and(measured, counted >= MEASURE_WARMUP)

    expected = [ca.if_else(ready, v * gain, told * told * steps * gain) for v in variances]
    on = ca.logic_or(ready, told > 0)
    post = _wiener_share(averages[0] + averages[1], expected[0] + expected[1], on)
    components = tuple(_wiener_share(a, e, on) for a, e in zip(averages, expected, strict=True))
    return Shares(post, components, layout.assemble({
        "band": ca.vertcat(*following), "average": ca.vertcat(*averages), "steps": steps,
        "kept": ca.vertcat(*kept_next), "variance": ca.vertcat(*variances), "count": counted,
        "run": run_next}))


def opened(full, low, share):
    """A low-pass opened by a gate's ``share``: its output ``low`` plus ``share`` of its
    complement, ``full`` being its input (module docstring)."""
    return low + share * (full - low)


def _wiener_share(average, expected, on):
    """``snr/(snr + HALF_OPEN)`` of the average's excess over the ``expected`` noise power
    (``snr = max(average/expected − 1, 0)``) while ``on``, else 0."""
    snr = ca.fmax(average / ca.fmax(expected, 1e-300) - 1.0, 0.0)
    return ca.if_else(on, snr / (snr + HALF_OPEN), 0.0)
