"""The base's pitch, rate and acceleration from the seat's two sensors (models/README.md §4.4).

The seat IMU's gyro sits on link 1, a rigid body: it measures the base's pitch rate ``ω`` itself
(with its bias and noise), and its derivative is the pitch acceleration ``α``. The inclinometer
is a pendulum at ``r = (inclinometer[1], inclinometer[2])`` on link 1 (link frame): it reads the
angle of the specific force in the base's frame,

    θ_m = atan2(g sin θ + a_x, g cos θ + a_y),   a_x = −α r_y − ω² r_x,   a_y = α r_x − ω² r_y

the tilt plus the horizontal acceleration over g — in a dig ten times the tilt itself, and of
the opposite sign at the rocking mode. Differentiating it for ``q̇_1``, ``q̈_1`` would put the
pendulum's swing into every joint-1 term. So the unit takes ``q̇_1 = ω``, ``q̈_1 = α`` from the
IMU and the tilt from the inclinometer corrected by the same ``ω``, ``α``:

    θ_t = θ_m − asin((a_x cos θ_m − a_y sin θ_m) / g)

(exact: the equation above solved for ``θ``). ``α`` is the IMU's noise differentiated, so ``θ_t``
is noisy at high frequencies, where the integrated rate is not; the pitch in use blends the two
in a first-order complementary filter of time constant ``τ = pitch_blend_time``:

    θ⁺ = (1 − h/τ) (θ + h/2 (ω + ω⁺)) + (h/τ) θ_t⁺

the tilt below ``1/(2πτ)``, the integrated rate above (exact for a tilt that changes at a
constant rate; the gyro's bias leaves a constant offset ``τ·bias``). An inclinometer that reads
the tilt alone (gyro-compensated, or mounted at the pivot) is ``r = (0, 0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from models.fmu.step_model import Variable
from models.fmu.step_model import parameter as _par
from models.machine import Machine
from models.machine_parameters import machine_variables

#: The state: the pitch in use and the IMU rate of the previous sample.
STATE_SIZE = 2


#: The inclinometer's own first-order low-pass, as the seat unit is told it and as the plant
#: gives its sensor one (one name, range and description in both FMUs); with it the ground's
#: identification lags the rest of the base's equation alike (models/README.md §4.3).
INCLINOMETER_LAG_DESCRIPTION = ("time constant of the inclinometer's own first-order low-pass,"
                                " if it has one (0: it reads the pendulum as it swings)")
INCLINOMETER_LAG_RANGE = (0.0, 1.0)


def pitch_parameters(machine: Machine) -> tuple[Variable, ...]:
    """The inclinometer's position (the machine's, under the plant's names: the seat point by
    default; (0, 0) for one that reads the tilt alone), the blend's time constant, the
    inclinometer's own lag and the extra range of the pendulum's reading."""
    return (
        *machine_variables(machine, ("inclinometer",)),
        _par("pitch_blend_time", "time constant of the blend of the inclinometer's tilt (below"
             " 1/(2 pi tau)) with the integrated IMU rate (above)", 2.0, "s", lo=0.01, hi=600),
        _par("inclinometer_lag", INCLINOMETER_LAG_DESCRIPTION, 0.0, "s",
             lo=INCLINOMETER_LAG_RANGE[0], hi=INCLINOMETER_LAG_RANGE[1]),
        _par("q1_reading_margin", "extra range of the inclinometer's reading q[1] beyond the"
             " base's pitch range and q_margin: a pendulum also reads the horizontal"
             " acceleration (0.5 rad: half a g)", 0.5, "rad", lo=0, hi=3),
    )


@dataclass(frozen=True)
class BasePitch:
    """The base's pitch in use, its rate and acceleration, and the blend's next state."""

    theta: ca.SX
    omega: ca.SX
    alpha: ca.SX
    state: ca.SX


def pendulum_tilt(reading, omega, alpha, r_x, r_y, gravity):
    """The tilt under a pendulum inclinometer's ``reading`` at ``(r_x, r_y)`` (module
    docstring)."""
    a_x = -alpha * r_y - omega**2 * r_x
    a_y = alpha * r_x - omega**2 * r_y
    ratio = (a_x * ca.cos(reading) - a_y * ca.sin(reading)) / ca.fmax(gravity, 1e-9)
    return reading - ca.asin(ca.fmin(ca.fmax(ratio, -1.0), 1.0))


def base_pitch(reading, omega, alpha, state: ca.SX, started, P, h: float) -> BasePitch:
    """The blended pitch (module docstring) from the conditioned inclinometer ``reading``, IMU
    rate ``omega`` and its derivative ``alpha``; at the first sample the pitch is the tilt."""
    tilt = pendulum_tilt(reading, omega, alpha, P["inclinometer[1]"], P["inclinometer[2]"],
                         P["gravity"])
    share = h / P["pitch_blend_time"]
    previous = ca.if_else(started, state[0], tilt)
    omega_before = ca.if_else(started, state[1], omega)
    integrated = previous + 0.5 * h * (omega_before + omega)
    theta = (1.0 - share) * integrated + share * tilt
    return BasePitch(theta, omega, alpha, ca.vertcat(theta, omega))
