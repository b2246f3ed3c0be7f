"""Soil at the bucket tip: ground profile, penalty contact, cutting, filling (models/README.md §6).

The ground is the line ``y = ground_y + ground_slope·x`` (a straight profile; ``y = 0`` by
default). With ``d`` the tip's depth below it, measured along the ground's normal ``n``:

    d_s   = knee(d)                                  0 above the ground, d − δ below 2δ, δ = 5 mm
    F_n   = max(0, B·sat(k·d_s/B)·(1 + α·ḋ))         Hunt–Crossley penalty contact, along n,
                                                     yielding at B = q_b·w·t_b
    F_cut = −κ·w·d_s · v / sqrt(|v|² + v_ε²)         cutting resistance, against the tip velocity v
    ṁ_in  = ρ·w·d_s·|v|_s·max(0, 1 − m/m_cap)          swept soil fills the bucket
    ṁ_out = r·m·max(0, phi_n − phi_dump)              outflow past the dump angle

with ``knee(d) = 2δ (x³ − x⁴/2)``, ``x = d/(2δ)``, on ``0 < d < 2δ`` (value, slope and
curvature continuous, so RK4 keeps its order across the ground line), ``sat`` the relief valve's
smooth saturation (:func:`models.plant.hydraulics.smooth_saturation`) and ``|v|_s =
sqrt(|v|² + (1 cm/s)²) − 1 cm/s``. Above the ground line every term is exactly zero, so a
bucket that never touches the soil feels nothing at all (the counterfactual twin of
models/README.md §6 is then the run itself, bit for bit). ``n·F_n + F_cut`` is the soil's force
**on** the bucket (models/README.md §1); the payload's weight is added by the plant. κ is the soil's
specific cutting resistance (N/m²), w the bucket's width, ρ the soil's bulk density, k the
ground's stiffness under the bucket, q_b the soil's penetration resistance (Pa) and t_b = 1 cm
the length of the teeth and lip that bear on the soil ahead of the cut: the ground under them
yields at ``B``. The magnitudes per soil class and where they come from are in
scenarios/README.md.

The ground keeps no memory of where it yielded or was cut (the profile stays a line): the
bearing force ``B`` is what the cutting edge meets wherever it is below the line.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from models.plant.hydraulics import smooth_saturation

#: Floors of the three denominators (Pa, m/s, kg), far below any soil's, so that a soil of no
#: penetration resistance, no cutting-speed regularisation or no density (0 is in their
#: declared ranges) gives forces and fills of 0, never 0/0, at a tip at rest.
FLOOR_BEARING, FLOOR_SPEED, FLOOR_MASS = 1e-6, 1e-12, 1e-9

#: Depth smoothing of the contact (m): half the width of the knee at the ground line, over which
#: the contact builds up (the soil surface's roughness); 5 mm keeps RK4's error at the teeth's
#: impact on compacted gravel below 1e-5 of the force's range.
DEPTH_SMOOTHING = 5e-3
#: Length of the teeth and lip bearing on the soil ahead of the cut (m).
BEARING_LENGTH = 0.01
#: Speed smoothing of the swept volume (m/s).
FILL_SPEED_SMOOTHING = 0.01


@dataclass(frozen=True)
class Soil:
    """Scenario soil (defaults: a medium loam on flat ground at y = 0; scenarios/README.md)."""

    stiffness: float = 6.0e6
    bearing: float = 4.8e5
    hunt_crossley: float = 0.5
    cutting: float = 1.4e5
    density: float = 1800.0
    cut_speed: float = 0.25
    ground_y: float = 0.0
    ground_slope: float = 0.0


#: Fields of :class:`Soil` with their unit and description (used by the plant and scenarios).
SOIL_FIELDS = {
    "stiffness": ("N/m", "penalty stiffness of the ground per metre of penetration"),
    "bearing": ("Pa", "penetration resistance of the ground under the bucket's teeth"),
    "hunt_crossley": ("s/m", "Hunt–Crossley damping of the penalty contact"),
    "cutting": ("N/m2", "specific cutting resistance (force per cut width and depth)"),
    "density": ("kg/m3", "bulk density of the soil filling the bucket"),
    "cut_speed": ("m/s", "speed regularising the cutting force's direction"),
    "ground_y": ("m", "ground height at x = 0"),
    "ground_slope": ("1", "ground slope dy/dx"),
}
#: The declared range (FMU min, max) of each field of :class:`Soil`: generous, beyond every soil
#: class of scenarios/README.md by a hundred or more (the stiffest ground there is 2.4e7 N/m, its
#: strongest 2.8e6 Pa and 8e5 N/m²), a density beyond any ore's, a ground line within the
#: chain's ±100 m.
SOIL_RANGES = {
    "stiffness": (0.0, 1e10),
    "bearing": (0.0, 1e9),
    "hunt_crossley": (0.0, 100.0),
    "cutting": (0.0, 1e9),
    "density": (0.0, 1e4),
    "cut_speed": (0.0, 100.0),
    "ground_y": (-100.0, 100.0),
    "ground_slope": (-100.0, 100.0),
}
#: The fields that may be negative; every other one is at least 0.
SIGNED_SOIL_FIELDS = frozenset(field for field, (low, _) in SOIL_RANGES.items() if low < 0.0)


def contact_depth(depth: ca.SX, width: float = DEPTH_SMOOTHING) -> ca.SX:
    """The depth the soil acts on: exactly 0 above the ground line, ``depth − width`` below
    ``2·width``, and ``2·width·(x³ − x⁴/2)``, ``x = depth/(2·width)``, between (value, slope
    and curvature continuous)."""
    x = depth / (2.0 * width)
    knee = 2.0 * width * (x**3 - 0.5 * x**4)
    return ca.if_else(depth <= 0.0, 0.0,
                      ca.if_else(depth < 2.0 * width, knee, depth - width))


@dataclass(frozen=True)
class TipSoil:
    """The soil's expressions at the tip: force on the bucket, depth, payload rates."""

    force: ca.SX
    depth: ca.SX
    fill_rate: ca.SX
    outflow_rate: ca.SX


def ground_depth(tip: ca.SX, soil: dict[str, ca.SX]) -> tuple[ca.SX, ca.SX]:
    """The tip's depth below the ground line along its normal, and that normal."""
    slope = soil["ground_slope"]
    norm = ca.sqrt(1.0 + slope**2)
    normal = ca.vertcat(-slope, 1.0) / norm
    return (soil["ground_y"] + slope * tip[0] - tip[1]) / norm, normal


def tip_soil(
    tip: ca.SX,
    tip_velocity: ca.SX,
    bucket_angle: ca.SX,
    payload: ca.SX,
    soil: dict[str, ca.SX],
    bucket: dict[str, ca.SX],
) -> TipSoil:
    """The soil's force on the bucket tip and the payload's fill and outflow rates (module
    docstring)."""
    depth, normal = ground_depth(tip, soil)
    d_s = contact_depth(depth)
    penetration_rate = -ca.dot(normal, tip_velocity)
    bearing = soil["bearing"] * bucket["width"] * BEARING_LENGTH
    elastic = bearing * smooth_saturation(soil["stiffness"] * d_s
                                          / ca.fmax(bearing, FLOOR_BEARING))
    normal_force = ca.fmax(0.0, elastic * (1.0 + soil["hunt_crossley"] * penetration_rate))
    speed = ca.fmax(ca.sqrt(ca.dot(tip_velocity, tip_velocity) + soil["cut_speed"] ** 2),
                    FLOOR_SPEED)
    cutting = -soil["cutting"] * bucket["width"] * d_s * tip_velocity / speed
    swept = (ca.sqrt(ca.dot(tip_velocity, tip_velocity) + FILL_SPEED_SMOOTHING**2)
             - FILL_SPEED_SMOOTHING)
    capacity_mass = ca.fmax(soil["density"] * bucket["capacity"], FLOOR_MASS)
    fill = (
        soil["density"] * bucket["width"] * d_s * swept
        * ca.fmax(0.0, 1.0 - payload / capacity_mass)
    )
    outflow = bucket["dump_rate"] * payload * ca.fmax(0.0, bucket_angle - bucket["dump_angle"])
    return TipSoil(
        force=normal * normal_force + cutting,
        depth=depth,
        fill_rate=fill,
        outflow_rate=outflow,
    )
