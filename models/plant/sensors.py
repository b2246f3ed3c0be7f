"""Seeded sensor noise inside a CasADi step (models/README.md §6): no Python at run time.

The generator is MINSTD (Park & Miller, multiplier 48271, modulus 2³¹ − 1), carried as one
double in the step's state: ``x' = 48271·x mod (2³¹ − 1)``. Every product stays below 2⁵³, so
``fmod`` is exact and CasADi's interpreter, the generated C and any libm give the same bits.
Uniforms ``x / (2³¹ − 1)`` lie in (0, 1) (never 0), Gaussians come from Box–Muller pairs.

A seed (an integer 0 … 2³¹ − 2) is mapped to the first state through a quadratic congruential
scramble modulo the prime 67 108 859 (< 2²⁶, so squares are exact too), so nearby seeds start
streams that are not simple multiples of each other.

The sensors' first-order lags (the bucket force estimate's, the inclinometer's) are stepped here
too (:func:`lagged_sample`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from models.sampling import STEP_SIZE
from models.seat.base_pitch import INCLINOMETER_LAG_DESCRIPTION, INCLINOMETER_LAG_RANGE
from models.vector_layout import VectorLayout

MODULUS = 2147483647.0
MULTIPLIER = 48271.0
SCRAMBLE_PRIME = 67108859.0
SCRAMBLE_ROUNDS = 3
WARM_UP = 4


@dataclass(frozen=True)
class SensorNoise:
    """Scenario sensor noise (standard deviations), the sensors' lags and biases.

    Defaults: a 16-bit absolute encoder's noise (5e-5 rad ≈ 0.003°), a MEMS inclinometer
    (1e-4 rad, no filter of its own), a pressure-based bucket force estimate (250 N noise,
    10 ms lag, biases of 300 N and −500 N: transducers of ±0.25 % of a 40 MPa range on the
    cylinders' areas, and the cylinders' seal friction, seen at the tip through the levers) and
    a MEMS gyro (2e-3 rad/s, bias 1e-3 rad/s).
    """

    encoder: float = 5e-5
    inclinometer: float = 1e-4
    inclinometer_lag: float = 0.0
    force: float = 250.0
    force_lag: float = 0.01
    force_bias_x: float = 300.0
    force_bias_y: float = -500.0
    imu: float = 2e-3
    imu_bias: float = 1e-3
    seed: float = 1.0


#: Fields of :class:`SensorNoise` with their plant parameter name, unit (None for the
#: Integer seed) and description.
NOISE_FIELDS = {
    "encoder": ("sigma_encoder", "rad", "standard deviation of the joint encoders' noise"),
    "inclinometer": ("sigma_inclinometer", "rad", "standard deviation of the base pitch"
                     " inclinometer's noise (q1)"),
    "inclinometer_lag": ("inclinometer_lag", "s", INCLINOMETER_LAG_DESCRIPTION),
    "force": ("sigma_force", "N", "standard deviation of the bucket force estimate's noise"),
    "force_lag": ("force_lag", "s", "time constant of the bucket force estimate's lag"),
    "force_bias_x": ("force_bias_x", "N", "constant bias of the bucket force estimate, x"),
    "force_bias_y": ("force_bias_y", "N", "constant bias of the bucket force estimate, y"),
    "imu": ("sigma_imu", "rad/s", "standard deviation of the seat IMU pitch rate's noise"),
    "imu_bias": ("imu_bias", "rad/s", "constant bias of the seat IMU pitch rate"),
    "seed": ("seed", None, "seed of the sensor noise (an integer 0 … 2³¹ − 2)"),
}
#: The declared range (FMU min, max) of each field of :class:`SensorNoise`: deviations and biases
#: a thousand times or more the defaults', the force estimate's lag up to 10 s and the
#: inclinometer's to 1 s (0: none), the seed 0 … 2³¹ − 2.
NOISE_RANGES = {
    "encoder": (0.0, 1.0),
    "inclinometer": (0.0, 1.0),
    "inclinometer_lag": INCLINOMETER_LAG_RANGE,
    "force": (0.0, 1e7),
    "force_lag": (0.0, 10.0),
    "force_bias_x": (-1e7, 1e7),
    "force_bias_y": (-1e7, 1e7),
    "imu": (0.0, 10.0),
    "imu_bias": (-10.0, 10.0),
    "seed": (0.0, MODULUS - 1.0),
}
#: The fields that may be negative (the biases); every other one is at least 0.
SIGNED_NOISE_FIELDS = frozenset(field for field, (low, _) in NOISE_RANGES.items() if low < 0.0)
#: The fields of :class:`SensorNoise` that are integers (FMU type Integer).
INTEGER_NOISE_FIELDS = frozenset({"seed"})


def sensor_lag_layout() -> VectorLayout:
    """The sensors' lag state: the force estimate's output (x, y) and the true force it was last
    stepped with, the inclinometer's output and the reading it was last stepped with."""
    layout = VectorLayout()
    layout.add("force", 2)
    layout.add("force_last", 2)
    layout.add("tilt")
    layout.add("tilt_last")
    return layout


SENSOR_LAG_SIZE = sensor_lag_layout().size


def lag_coefficients(time_constant: ca.SX) -> ca.SX:
    """``(e^{−x}, (1 − e^{−x})/x)``, ``x = STEP_SIZE/T``: what :func:`lagged_sample` needs of the
    lag's time constant ``T``, computed once per run (``T = 0`` gives ``(0, 0)``)."""
    x = STEP_SIZE / time_constant
    return ca.vertcat(ca.exp(-x), -ca.expm1(-x) / x)


def lagged_sample(lagged: ca.SX, last: ca.SX, value: ca.SX, coefficients: ca.SX) -> ca.SX:
    """The first-order lag ``T·l̇ = v − l`` stepped exactly over one step (``STEP_SIZE``) for an
    input linear from ``last`` to ``value``, with the lag's :func:`lag_coefficients`: the lag's
    delay is ``T`` at every frequency the step resolves (holding the end's value instead would
    make it half a step shorter). ``T = 0`` gives the value itself, bit for bit."""
    decay, behind = coefficients[0], coefficients[1]
    return value + decay * (lagged - last) - behind * (value - last)


def lcg_next(x: ca.SX) -> ca.SX:
    """One MINSTD step."""
    return ca.fmod(MULTIPLIER * x, MODULUS)


def seed_state(seed: ca.SX) -> ca.SX:
    """The generator's first state for a seed (quadratic scramble, then a warm-up)."""
    t = ca.fmod(ca.floor(ca.fabs(seed)), MODULUS)
    a = ca.fmod(t, SCRAMBLE_PRIME)
    for _ in range(SCRAMBLE_ROUNDS):
        a = ca.fmod(a * a + 12345.0, SCRAMBLE_PRIME)
    x = 1.0 + ca.fmod(31.0 * a + t, MODULUS - 1.0)
    for _ in range(WARM_UP):
        x = lcg_next(x)
    return x


def gaussians(x: ca.SX, count: int) -> tuple[list[ca.SX], ca.SX]:
    """``count`` standard normal draws (Box–Muller on successive uniforms) and the next state."""
    out: list[ca.SX] = []
    while len(out) < count:
        x = lcg_next(x)
        u1 = x / MODULUS
        x = lcg_next(x)
        u2 = x / MODULUS
        radius = ca.sqrt(-2.0 * ca.log(u1))
        out += [radius * ca.cos(2.0 * math.pi * u2), radius * ca.sin(2.0 * math.pi * u2)]
    return out[:count], x
