"""The best any estimator of the ground can do from the seat's gyro: the Cramér–Rao bound.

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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from harness.runs import Run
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
    augmented = np.zeros((4, 4))
    augmented[2, 3] = 1.0
    held = None
    for i, m in enumerate(inertia):
        positions[i], rates[i] = states
        if m != held:
            augmented[:2, :3] = h * np.array([[0.0, 1.0, 0.0], [-k_b / m, -c_b / m, 1.0 / m]])
            step = linalg.expm(augmented)
            held = m
        states = step[:2, :2] @ states + np.outer(step[:2, 2], drives[i]) \
            + np.outer(step[:2, 3], ramps[i])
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


def spell_information(inertia: np.ndarray, theta: np.ndarray, omega: np.ndarray, k_b: float,
                      c_b: float, sigma: float, h: float, inclinometer: Inclinometer | None = None,
                      alpha: np.ndarray | None = None) -> np.ndarray:
    """The Fisher information of ``(ln k_b, ln c_b)`` from one spell of full contact (module
    docstring), its initial state and the rest moment left free; with an ``inclinometer`` (and
    the spell's acceleration ``alpha``) from both sensors."""
    n = theta.size
    drives = np.column_stack([-k_b * (theta - theta[0]), -c_b * omega, np.zeros(n),
                              np.zeros(n), np.ones(n)])
    starts = np.array([[0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0]])
    motion = response_motion(inertia, c_b, k_b, drives, starts, h)
    columns = motion.rates / sigma
    if inclinometer is not None:
        if alpha is None:
            raise ValueError("the inclinometer's sensitivities need the spell's acceleration")
        gains = pendulum_gains(theta, omega, alpha, inclinometer)
        reading = (gains[:, :1] * motion.positions + gains[:, 1:2] * motion.rates
                   + gains[:, 2:] * motion.accelerations) / inclinometer.sigma
        columns = np.vstack([columns, reading])
    scale = np.linalg.norm(columns, axis=0)
    scale[scale == 0.0] = 1.0
    unit = columns / scale
    information = unit.T @ unit
    own, cross, nuisance = information[:2, :2], information[:2, 2:], information[2:, 2:]
    reduced = own - cross @ np.linalg.pinv(nuisance) @ cross.T
    return reduced * np.outer(scale[:2], scale[:2])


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
                      alpha: np.ndarray | None = None) -> GroundBound:
    """The bound (module docstring) over the given spells of a record sampled every ``h``,
    from the gyro alone or, with an ``inclinometer`` and the record's acceleration ``alpha``,
    from both sensors."""
    information = np.zeros((2, 2))
    for a, b in spells:
        information += spell_information(
            inertia[a:b], theta[a:b], omega[a:b], k_b, c_b, sigma, h, inclinometer,
            None if alpha is None else alpha[a:b])
    covariance = np.linalg.inv(information)
    return GroundBound(k_b=float(np.sqrt(covariance[0, 0])),
                       c_b=float(np.sqrt(covariance[1, 1])), spells=len(spells),
                       seconds=sum(b - a for a, b in spells) * h)


def ground_bound(run: Run, k_b: float, c_b: float, sigma: float,
                 inclinometer_sigma: float | None = None) -> GroundBound:
    """The bound over a plant run's spells of full contact, on the site's ground ``k_b``,
    ``c_b`` (the plant's), for a gyro of noise ``sigma`` (rad/s per sample) and, given its
    noise ``inclinometer_sigma`` (rad per sample), the plant's inclinometer at the seat point
    too; the base's motion, the tracks' contact and the pose's inertia from the run's truth."""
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
    return bound_from_spells(spells, inertia, q[:, 0], dq[:, 0], k_b, c_b, sigma, h,
                             inclinometer, ddq[:, 0])
