"""The best any estimator of the ground can do from the seat's sensors: the Cramér–Rao bound.

The unit identifies ``k_b`` and ``c_b`` from the base's rocking (models/README.md §4.3). How
well the rocking of a run can tell them at all is a property of the run and the sensor, not of
the estimator: on full contact the base obeys

    M₁₁ θ̈ + c_b θ̇ + k_b (θ − θ_rest) = −d

(``d`` the driving torque of all sources, ``M₁₁`` the pose's inertia about the pivot), and the
gyro reads ``ω = θ̇`` plus white noise of standard deviation ``σ`` per sample. With ``d`` known
exactly (an optimistic premise: the unit's own ``d`` carries the force estimate's noise and lag),
the Fisher information of ``ϑ = (ln k_b, ln c_b)`` over a spell is ``Jᵀ J / σ²``, ``J`` the
sensitivities of the gyro's reading to the parameters:

    M₁₁ ẍ_k + c_b ẋ_k + k_b x_k = −k_b (θ − θ₀),   M₁₁ ẍ_c + c_b ẋ_c + k_b x_c = −c_b θ̇

from rest at the spell's start (``ẋ`` is what the gyro sees). Each spell of full contact is a
record of its own: its initial tilt and rate and the spring's rest moment are unknown (the
nuisance columns of ``J``: the free responses and the response to a constant torque), and their
share of the information is taken out (the Schur complement). The spells' informations add;
the inverse of the sum bounds the covariance of any unbiased estimate of ``ϑ``, so its diagonal's
square roots are the least relative standard deviations of ``k_b`` and ``c_b`` (returned by
:func:`ground_bound`). The responses run on the record's own samples, each step exact for an
input linear between samples with ``M₁₁`` held over it.

An estimator that also reads the inclinometer can do better: the pendulum at ``(r_x, r_y)`` on
link 1 reads ``atan2(g sin θ − θ̈ r_y − θ̇² r_x, g cos θ + θ̈ r_x − θ̇² r_y)``, about
``θ − (r_y/g) θ̈`` (models/README.md §4.4), with white noise of its own. Given an
:class:`Inclinometer`, its reading's sensitivities (the reading's partial derivatives along the
record's motion times the responses' tilt, rate and acceleration) join the gyro's, each sensor
weighted by its own noise: the bound for an estimator that reads both, as the unit does not. A
constant offset of the reading needs no nuisance of its own: in the reading's small-angle form
it is the rest moment's column (a constant tilt), and with both free the two nearly equal
columns hand the bound to the reading's second-order terms (a quarter apart on the test's
record with its exact and its small-angle partials).

The drive, too, is known only as the bucket force estimate knows it: its white noise reaches
``d`` through the force's lever about the pivot (:func:`force_lever`), rocks the base and, since
the inclinometer reads the acceleration the drive sets, sits in that sensor's reading of the
same sample. Given the drive's error per sample, the readings' noise is then the sensors' own
plus the base's response to that error, Gaussian with a covariance ``Σ`` that depends on the
ground. Its information has two parts: ``Jᵀ Σ⁻¹ J`` of the known drive's sensitivities, whitened
by the innovations of a Kalman filter on that noise model (:func:`whitened_information`; the
filter carries the cross-covariance of the state's and the reading's noise, the same draw), and
what the noise's own spectrum tells of the ground (:func:`spectral_information`, Whittle's sum
over the spell's frequencies on the spell's mean pose). The encoders' noise in the model's
coupling torques is left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from harness.runs import Run
from models.machine import Machine
from models.mechanics.decomposition import decompose

#: The least share of the whole track length on the ground that counts as full contact.
FULL_CONTACT = 0.999
#: The shortest spell of full contact that counts (s).
SHORTEST_SPELL = 0.5


@dataclass(frozen=True)
class GroundBound:
    """The least relative standard deviations of ``k_b`` and ``c_b`` over a record."""

    k_b: float
    c_b: float
    spells: int
    seconds: float
    """The length of the spells of full contact the bound counts."""


@dataclass(frozen=True)
class Inclinometer:
    """A pendulum inclinometer on link 1: its position in the link's frame (m), the standard
    deviation of its white noise (rad per sample) and the gravity it reads (m/s²)."""

    point: tuple[float, float]
    sigma: float
    gravity: float


@dataclass(frozen=True)
class Motion:
    """Tilts, rates and accelerations at the samples, one column per drive."""

    positions: np.ndarray
    rates: np.ndarray
    accelerations: np.ndarray


def response_motion(inertia: np.ndarray, c_b: float, k_b: float, drives: np.ndarray,
                    starts: np.ndarray, h: float) -> Motion:
    """The motion of ``M₁₁ ẍ + c_b ẋ + k_b x = drive`` at the samples, one column per drive
    (``drives``: samples × columns) and initial state (``starts``: 2 × columns), each step
    exact for an input linear between samples and ``M₁₁`` held over the step (the step's
    matrix exponential is taken again only where ``M₁₁`` changes); the acceleration is the
    equation's at each sample."""
    states = np.array(starts, dtype=float)
    ramps = np.diff(drives, axis=0, append=drives[-1:])
    positions, rates = np.empty(drives.shape), np.empty(drives.shape)
    held = None
    for i, m in enumerate(inertia):
        positions[i], rates[i] = states
        if m != held:
            transition, held_gain, ramp_gain = step_matrices(m, c_b, k_b, h)
            held = m
        states = transition @ states + np.outer(held_gain, drives[i]) \
            + np.outer(ramp_gain, ramps[i])
    accelerations = (drives - c_b * rates - k_b * positions) / inertia[:, None]
    return Motion(positions, rates, accelerations)


def response_rates(inertia: np.ndarray, c_b: float, k_b: float, drives: np.ndarray,
                   starts: np.ndarray, h: float) -> np.ndarray:
    """The rates of :func:`response_motion` (what the gyro sees)."""
    return response_motion(inertia, c_b, k_b, drives, starts, h).rates


def pendulum_reading(theta: np.ndarray, omega: np.ndarray, alpha: np.ndarray,
                     inclinometer: Inclinometer) -> np.ndarray:
    """What the pendulum reads on a base at tilt ``theta``, rate ``omega`` and acceleration
    ``alpha`` (module docstring)."""
    r_x, r_y = inclinometer.point
    g = inclinometer.gravity
    return np.arctan2(g * np.sin(theta) - alpha * r_y - omega**2 * r_x,
                      g * np.cos(theta) + alpha * r_x - omega**2 * r_y)


def pendulum_gains(theta: np.ndarray, omega: np.ndarray, alpha: np.ndarray,
                   inclinometer: Inclinometer) -> np.ndarray:
    """The reading's partial derivatives by the tilt, the rate and the acceleration at each
    sample (samples × 3)."""
    r_x, r_y = inclinometer.point
    g = inclinometer.gravity
    across = g * np.sin(theta) - alpha * r_y - omega**2 * r_x
    along = g * np.cos(theta) + alpha * r_x - omega**2 * r_y
    square = across**2 + along**2

    def gain(d_across: np.ndarray, d_along: np.ndarray) -> np.ndarray:
        return (along * d_across - across * d_along) / square

    return np.column_stack([gain(g * np.cos(theta), -g * np.sin(theta)),
                            gain(-2.0 * omega * r_x, -2.0 * omega * r_y),
                            gain(np.full_like(theta, -r_y), np.full_like(theta, r_x))])


def step_matrices(inertia: float, c_b: float, k_b: float,
                  h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The base's state transition over one step of ``M₁₁ ẍ + c_b ẋ + k_b x = drive``, the gain
    of the drive's value at the step's start held over it, and that of its change over the step
    taken linearly (the matrix exponential of the system augmented by the drive and its ramp).
    """
    augmented = np.zeros((4, 4))
    augmented[2, 3] = 1.0
    augmented[:2, :3] = h * np.array([[0.0, 1.0, 0.0], [-k_b / inertia, -c_b / inertia,
                                                        1.0 / inertia]])
    step = linalg.expm(augmented)
    return step[:2, :2], step[:2, 2], step[:2, 3]


@dataclass(frozen=True)
class Readings:
    """How the sensors read the base at each sample: ``rows[i] @ (θ, θ̇)`` plus ``feed[i]``
    times the drive's error (the inclinometer reads the acceleration, which the drive sets at
    once), and each sensor's own noise (standard deviations per sample)."""

    rows: np.ndarray
    feed: np.ndarray
    sigma: np.ndarray


def readings(inertia: np.ndarray, k_b: float, c_b: float, sigma: float,
             inclinometer: Inclinometer | None, gains: np.ndarray | None) -> Readings:
    """The gyro's (and, given the pendulum's ``gains`` along the record, the inclinometer's)
    reading of the base's tilt and rate, the acceleration replaced by the base's equation."""
    n = inertia.size
    gyro = np.tile([0.0, 1.0], (n, 1))
    if inclinometer is None or gains is None:
        return Readings(gyro[:, None, :], np.zeros((n, 1)), np.array([sigma]))
    pendulum = np.column_stack([gains[:, 0] - gains[:, 2] * k_b / inertia,
                                gains[:, 1] - gains[:, 2] * c_b / inertia])
    return Readings(np.stack([gyro, pendulum], axis=1),
                    np.column_stack([np.zeros(n), -gains[:, 2] / inertia]),
                    np.array([sigma, inclinometer.sigma]))


def whitened_information(measured: np.ndarray, inertia: np.ndarray, k_b: float, c_b: float,
                         read: Readings, drive_sigma: np.ndarray, h: float) -> np.ndarray:
    """``Jᵀ Σ⁻¹ J`` for the sensitivities ``measured`` (samples × sensors × columns) when the
    noise of the readings ``Σ`` is the sensors' own plus the base's response to the drive's
    error (white, ``drive_sigma`` per sample, held over its step): the innovations of a
    Kalman filter on that noise model whiten the columns. The drive's error drives the state
    and enters the inclinometer's reading of the same sample, so the filter carries the
    cross-covariance of the two. Its state starts known at the spell's start, where the
    initial state's own nuisance columns take over."""
    columns = measured.shape[2]
    estimate = np.zeros((2, columns))
    covariance = np.zeros((2, 2))
    information = np.zeros((columns, columns))
    own = np.diag(read.sigma**2)
    held = None
    for i, m in enumerate(inertia):
        if m != held:
            transition, gain, _ = step_matrices(m, c_b, k_b, h)
            held = m
        rows, feed, variance = read.rows[i], read.feed[i], drive_sigma[i] ** 2
        innovation_cov = rows @ covariance @ rows.T + own + variance * np.outer(feed, feed)
        innovation = measured[i] - rows @ estimate
        information += innovation.T @ np.linalg.solve(innovation_cov, innovation)
        cross = -variance * np.outer(gain, feed)
        kalman = np.linalg.solve(innovation_cov, (transition @ covariance @ rows.T + cross).T).T
        estimate = transition @ estimate + kalman @ innovation
        covariance = transition @ covariance @ transition.T + variance * np.outer(gain, gain) \
            - kalman @ innovation_cov @ kalman.T
    return information


def noise_spectra(inertia: float, k_b: float, c_b: float, read_rows: np.ndarray,
                  read_feed: np.ndarray, sigma: np.ndarray, drive_sigma: float,
                  frequencies: np.ndarray, h: float) -> np.ndarray:
    """The readings' noise's spectral density matrices (frequencies × sensors × sensors) at
    the normalised ``frequencies`` (rad per sample) on a pose held still: the sensors' own
    white noise plus the base's response to the drive's error."""
    transition, gain, _ = step_matrices(inertia, c_b, k_b, h)
    z = np.exp(1j * frequencies)[:, None, None]
    resolvent = np.linalg.inv(z * np.eye(2) - transition)
    response = read_rows @ resolvent @ (-gain) + read_feed
    return drive_sigma**2 * response[:, :, None] * response[:, None, :].conj() \
        + np.diag(sigma**2)


def spectral_information(samples: int, inertia: float, k_b: float, c_b: float, sigma: float,
                         inclinometer: Inclinometer | None, gains: np.ndarray | None,
                         drive_sigma: float, h: float) -> np.ndarray:
    """What the noise's own spectrum tells of ``(ln k_b, ln c_b)`` over ``samples`` samples
    (Whittle's approximation: the sum over the record's positive frequencies of
    ``tr(S⁻¹ ∂S S⁻¹ ∂S)``): the drive's error rocks the base at its mode, whose width is the
    damping, whatever the drive's known part does. The pose held still, read by the gyro of
    noise ``sigma`` and, given the pendulum's ``gains`` there, the ``inclinometer``."""
    frequencies = 2.0 * np.pi * np.arange(1, (samples + 1) // 2) / samples
    step = 1e-4

    def spectra(log_k: float, log_c: float) -> np.ndarray:
        k, c = k_b * np.exp(log_k), c_b * np.exp(log_c)
        read = readings(np.array([inertia]), k, c, sigma, inclinometer,
                        None if gains is None else gains[None, :])
        return noise_spectra(inertia, k, c, read.rows[0], read.feed[0], read.sigma,
                             drive_sigma, frequencies, h)

    density = spectra(0.0, 0.0)
    slopes = [(spectra(step, 0.0) - spectra(-step, 0.0)) / (2 * step),
              (spectra(0.0, step) - spectra(0.0, -step)) / (2 * step)]
    weighted = [np.linalg.solve(density, slope) for slope in slopes]
    return np.array([[np.einsum("fij,fji->", a, b).real for b in weighted] for a in weighted])


def spell_information(inertia: np.ndarray, theta: np.ndarray, omega: np.ndarray, k_b: float,
                      c_b: float, sigma: float, h: float, inclinometer: Inclinometer | None = None,
                      alpha: np.ndarray | None = None,
                      drive_sigma: np.ndarray | None = None) -> np.ndarray:
    """The Fisher information of ``(ln k_b, ln c_b)`` from one spell of full contact (module
    docstring), its initial state and the rest moment left free; with an ``inclinometer`` (and
    the spell's acceleration ``alpha``) from both sensors; with ``drive_sigma`` (the driving
    torque's error per sample, white) for a drive known only as the force estimate knows it."""
    n = theta.size
    drives = np.column_stack([-k_b * (theta - theta[0]), -c_b * omega, np.zeros(n),
                              np.zeros(n), np.ones(n)])
    starts = np.array([[0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0]])
    motion = response_motion(inertia, c_b, k_b, drives, starts, h)
    measured = [motion.rates]
    gains = None
    if inclinometer is not None:
        if alpha is None:
            raise ValueError("the inclinometer's sensitivities need the spell's acceleration")
        gains = pendulum_gains(theta, omega, alpha, inclinometer)
        measured.append(gains[:, :1] * motion.positions + gains[:, 1:2] * motion.rates
                        + gains[:, 2:] * motion.accelerations)
    read = readings(inertia, k_b, c_b, sigma, inclinometer, gains)
    measured = np.stack(measured, axis=1)
    if drive_sigma is None or not np.any(drive_sigma):
        columns = (measured / read.sigma[None, :, None]).reshape(-1, measured.shape[2])
        scale = np.linalg.norm(columns, axis=0)
        scale[scale == 0.0] = 1.0
        unit = columns / scale
        unit = unit.T @ unit
        spectral = np.zeros((2, 2))
    else:
        information = whitened_information(measured, inertia, k_b, c_b, read, drive_sigma, h)
        scale = np.sqrt(np.diag(information))
        scale[scale == 0.0] = 1.0
        unit = information / np.outer(scale, scale)
        spectral = spectral_information(
            n, float(np.mean(inertia)), k_b, c_b, sigma, inclinometer,
            None if gains is None else gains.mean(axis=0),
            float(np.sqrt(np.mean(drive_sigma**2))), h)
    own, cross, nuisance = unit[:2, :2], unit[:2, 2:], unit[2:, 2:]
    reduced = own - cross @ np.linalg.pinv(nuisance) @ cross.T
    return reduced * np.outer(scale[:2], scale[:2]) + spectral


def full_contact_spells(contact: np.ndarray, h: float) -> list[tuple[int, int]]:
    """``(start, stop)`` sample ranges where the whole track length is on the ground, at least
    :data:`SHORTEST_SPELL` long."""
    full = np.r_[False, contact >= FULL_CONTACT, False]
    edges = np.flatnonzero(np.diff(full.astype(int)))
    return [(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)
            if (b - a) * h >= SHORTEST_SPELL]


def bound_from_spells(spells: list[tuple[int, int]], inertia: np.ndarray, theta: np.ndarray,
                      omega: np.ndarray, k_b: float, c_b: float, sigma: float,
                      h: float, inclinometer: Inclinometer | None = None,
                      alpha: np.ndarray | None = None,
                      drive_sigma: np.ndarray | None = None) -> GroundBound:
    """The bound (module docstring) over the given spells of a record sampled every ``h``,
    from the gyro alone or, with an ``inclinometer`` and the record's acceleration ``alpha``,
    from both sensors; with the driving torque's error per sample ``drive_sigma``, for a drive
    known as the force estimate knows it."""
    information = np.zeros((2, 2))
    for a, b in spells:
        information += spell_information(
            inertia[a:b], theta[a:b], omega[a:b], k_b, c_b, sigma, h, inclinometer,
            None if alpha is None else alpha[a:b],
            None if drive_sigma is None else drive_sigma[a:b])
    covariance = np.linalg.inv(information)
    return GroundBound(k_b=float(np.sqrt(covariance[0, 0])),
                       c_b=float(np.sqrt(covariance[1, 1])), spells=len(spells),
                       seconds=sum(b - a for a, b in spells) * h)


def force_lever(machine: Machine, q: np.ndarray) -> np.ndarray:
    """The length of the bucket force's lever about the base's pivot at each pose (m): the
    driving torque's error per newton of the force estimate's error, whatever its direction."""
    zero = np.zeros_like(q)
    arms = [decompose(machine, q, zero, zero, np.tile(unit, (q.shape[0], 1))).tau_ex[:, 0]
            for unit in ((1.0, 0.0), (0.0, 1.0))]
    return np.hypot(*arms)


def ground_bound(run: Run, k_b: float, c_b: float, sigma: float,
                 inclinometer_sigma: float | None = None,
                 force_sigma: float | None = None) -> GroundBound:
    """The bound over a plant run's spells of full contact, on the site's ground ``k_b``,
    ``c_b`` (the plant's), for a gyro of noise ``sigma`` (rad/s per sample) and, given its
    noise ``inclinometer_sigma`` (rad per sample), the plant's inclinometer at the seat point
    too; given ``force_sigma`` (N per sample and axis), for a driving torque that carries the
    bucket force estimate's white noise through its lever; the base's motion, the tracks'
    contact and the pose's inertia from the run's truth."""
    signals = run.signals
    n = run.machine.n
    q, dq, ddq = (signals[[f"true_{name}{i}" for i in range(1, n + 1)]].to_numpy(dtype=float)
                  for name in ("q", "dq", "ddq"))
    inertia = decompose(run.machine, q, dq, ddq).M[:, 0, 0]
    t = signals["t"].to_numpy(dtype=float)
    h = float(np.median(np.diff(t)))
    spells = full_contact_spells(signals["true_track_contact"].to_numpy(dtype=float), h)
    inclinometer = (None if inclinometer_sigma is None else
                    Inclinometer(run.machine.seat.point, inclinometer_sigma,
                                 run.machine.gravity))
    drive_sigma = None if force_sigma is None else force_sigma * force_lever(run.machine, q)
    return bound_from_spells(spells, inertia, q[:, 0], dq[:, 0], k_b, c_b, sigma, h,
                             inclinometer, ddq[:, 0], drive_sigma)
