"""Lumbar-load proxy: L5/S1 compression of a seated operator in the sagittal plane
(harness/README.md, Scores; Benchmarks), with the upper body rigidly on the seat (quasi-static)
or coupled to it through a biodynamic spring–damper whose resonance lies in the 4–5 Hz band.

The paper's lumbar index (Tsuchiya et al.'s disc-compression system) is not public; this is a
documented stand-in. The operator's upper body (trunk, head, arms) is one rigid segment of mass
``m_u = upper_body_fraction · body_mass`` whose mass centre G lies ``com_distance`` up the trunk
from L5/S1 (point P). The trunk's axis is ``e = (−sin φ, cos φ)`` (angles counter-clockwise
about z with x forward and y up, so a negative posture offset leans the trunk forward) and
``e⊥ = (−e_y, e_x)``.

**Newton–Euler** for the upper body, gravity ``g⃗ = (0, −g)``, given its motion (trunk angle
φ, angular acceleration α_t, the vector ``G − P`` and G's acceleration ``a_G``):

* joint force on the upper body at L5/S1: ``F_j = m_u (a_G − g⃗)``;
* moment about L5/S1 the lower body must supply: ``M = I_u α_t + (G − P) × m_u (a_G − g⃗)``
  (2-D cross product, counter-clockwise positive: the extensor direction, which pulls a
  forward-leaning trunk back);
* the erector spinae, a force along the trunk at lever ``muscle_lever`` behind L5/S1, balances
  it: ``F_m = max(M, 0)/muscle_lever`` (a flexor demand, M < 0, would be met by the abdominal
  muscles, not modelled: it adds no erector force);
* disc compression = muscle force + axial component of the joint force:
  ``C = F_m + F_j · e``.

**Quasi-static model** (:func:`compression`): the trunk keeps its posture on the seat,
``φ = θ + posture_offset``, ``α_t = α`` (θ, ω, α: the seat's pitch), ``G − P = r e``, and
``a_G = a_P + α r e⊥ − ω² r e`` with ``r = com_distance`` and ``a_P`` the seat point's
acceleration.

**Biodynamic model** (:func:`biodynamic_compression`): the seated body's principal resonance.
Fairley and Griffin ("The apparent mass of the seated human body: vertical vibration",
J. Biomechanics 22(2), 1989, 81–94) represent the apparent mass of 60 seated subjects by a mass
on a spring–damper over a mass moving with the seat, with natural frequency ``f0 = 5 Hz``
(31.4 rad/s) and damping ratio ``ζ = 0.475`` (as summarised in M. J. Griffin's chapter on
human body vibration in the *Biomedical Engineering and Design Handbook*, vol. 1, 2009). Here
the upper body is that moving mass: its motion is the motion it would have on a rigid trunk,
passed through the base-excitation transmissibility of that oscillator,

    T(s) = (2ζω0 s + ω0²) / (s² + 2ζω0 s + ω0²),      ω0 = 2π f0,

in each planar degree of freedom (G's two coordinates and the trunk's pitch), linear and
small-angle: ``G = T[G_rigid]``, ``a_G = T[a_G,rigid]``, ``φ = T[θ] + posture_offset``,
``α_t = T[α]``, while L5/S1 moves with the seat. Newton–Euler above then gives the moment and
force the spine carries to move the upper body that way. ``|T|`` peaks at
``f0·√(√(1+8ζ²) − 1)/(2ζ) = 4.32 Hz`` with 1.51, is 1.00 at 0 Hz and 1.04 at 1 Hz, so the
compression fluctuation in 4–5 Hz is half as large again as the quasi-static model's while
the slow motion is carried the same (for small motion about L5/S1 it is exactly ``T`` applied
to the quasi-static fluctuation; with L5/S1 above the seat's pivot one more term, the trunk
lagging the pelvis's displacement, makes it 1.52× at 4.5 Hz — the closed form the tests
check). The parameters come from vertical vibration; applying the same coupling to
fore-and-aft motion and pitch is this model's assumption. ``T`` is applied per frequency bin
to the record minus its first value (the body at rest in its first pose), zero-padded by
``pad_s`` so the circular convolution is the linear one (decay ``ζω0 = 14.9 s⁻¹``).

Two places: the remote cockpit, where the motion seat pitches about its own
pivot and L5/S1 sits at ``cockpit_offset`` from the pivot in the seat frame (identical for
every design); and the real machine, where L5/S1 is the machine's seat point on link 1
(``Machine.seat.point``) and link 1 pitches with q1 about the ground pivot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.scores.spectra import filtered_per_bin

#: NIOSH (1981) action limit for L5/S1 compression (N).
NIOSH_ACTION_LIMIT = 3400.0
#: Fairley & Griffin (1989): natural frequency (Hz) and damping ratio of the seated body.
TRUNK_FREQUENCY_HZ = 5.0
TRUNK_DAMPING_RATIO = 0.475


@dataclass(frozen=True)
class LumbarParameters:
    """Every constant of the proxy (SI units).

    Attributes
    ----------
    body_mass : operator mass (kg); default 75 kg.
    upper_body_fraction : upper-body share of body mass (trunk, head, arms); default 0.55.
    com_distance : upper-body mass centre's distance up the trunk from L5/S1 (m); default 0.25.
    radius_of_gyration : upper body's radius of gyration about its mass centre (m), so
        ``I_u = m_u k²``; 0.17 m is a uniform 0.6 m segment (``L/√12``).
    posture_offset : trunk angle relative to the seat (rad, counter-clockwise positive); the
        default −0.349 rad (20° forward lean) is an excavator operator watching the bucket.
    muscle_lever : erector spinae moment arm about L5/S1 (m); default 0.05.
    cockpit_offset : L5/S1 relative to the motion seat's pitch pivot, seat frame (m): 0.30 m
        above it (pivot under the seat pan, L5/S1 about 0.1 m above the pan).
    gravity : (m/s²).
    action_limit : NIOSH action limit (N).
    trunk_frequency_hz, trunk_damping_ratio : the biodynamic coupling (module notes).
    """

    body_mass: float = 75.0
    upper_body_fraction: float = 0.55
    com_distance: float = 0.25
    radius_of_gyration: float = 0.17
    posture_offset: float = -0.349
    muscle_lever: float = 0.05
    cockpit_offset: tuple[float, float] = (0.0, 0.30)
    gravity: float = 9.81
    action_limit: float = NIOSH_ACTION_LIMIT
    trunk_frequency_hz: float = TRUNK_FREQUENCY_HZ
    trunk_damping_ratio: float = TRUNK_DAMPING_RATIO

    @property
    def upper_body_mass(self) -> float:
        return self.upper_body_fraction * self.body_mass

    @property
    def upper_body_inertia(self) -> float:
        return self.upper_body_mass * self.radius_of_gyration**2


def _rotate(theta: np.ndarray, v: tuple[float, float]) -> np.ndarray:
    """``R(θ) v`` for every θ: (N, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c * v[0] - s * v[1], s * v[0] + c * v[1]], axis=-1)


def _axis(phi: np.ndarray) -> np.ndarray:
    """Trunk axis ``e = (−sin φ, cos φ)`` for every φ: (N, 2)."""
    return np.stack([-np.sin(phi), np.cos(phi)], axis=-1)


def _perp(v: np.ndarray) -> np.ndarray:
    """``ẑ × v`` for every row: (−v_y, v_x)."""
    return np.stack([-v[:, 1], v[:, 0]], axis=-1)


def pivot_point_acceleration(
    theta: np.ndarray, omega: np.ndarray, alpha: np.ndarray, offset: tuple[float, float]
) -> np.ndarray:
    """World acceleration (N, 2) of a point at ``offset`` (body frame) of a body pitching
    about a fixed pivot: ``α ẑ×r − ω² r``, ``r = R(θ) offset``."""
    r = _rotate(np.asarray(theta, float), offset)
    return alpha[:, None] * _perp(r) - (omega**2)[:, None] * r


def _motion(theta, omega, alpha, a_P) -> tuple[np.ndarray, ...]:
    theta, omega, alpha = (np.asarray(v, dtype=float) for v in (theta, omega, alpha))
    a_P = np.asarray(a_P, dtype=float).reshape(-1, 2)
    if not theta.shape == omega.shape == alpha.shape == (a_P.shape[0],):
        raise ValueError(
            f"lumbar: theta, omega, alpha and a_P must have one value per sample, got"
            f" {theta.shape}, {omega.shape}, {alpha.shape}, {a_P.shape}"
        )
    return theta, omega, alpha, a_P


def _newton_euler(phi: np.ndarray, alpha_t: np.ndarray, arm: np.ndarray, a_G: np.ndarray,
                  params: LumbarParameters) -> np.ndarray:
    """Compression (N) from the upper body's motion (module notes): trunk angle ``phi``,
    angular acceleration ``alpha_t``, ``arm = G − P`` and ``a_G``, each per sample."""
    m = params.upper_body_mass
    specific = a_G - np.array([0.0, -params.gravity])
    moment = params.upper_body_inertia * alpha_t + m * (
        arm[:, 0] * specific[:, 1] - arm[:, 1] * specific[:, 0]
    )
    muscle = np.maximum(moment, 0.0) / params.muscle_lever
    return muscle + m * np.sum(specific * _axis(phi), axis=-1)


def compression(
    theta: np.ndarray,
    omega: np.ndarray,
    alpha: np.ndarray,
    a_P: np.ndarray,
    params: LumbarParameters = LumbarParameters(),
) -> np.ndarray:
    """Quasi-static L5/S1 compression (N): the trunk pitches with the seat (module notes).

    Parameters
    ----------
    theta, omega, alpha : seat pitch angle (rad), rate (rad/s), acceleration (rad/s²), (N,).
    a_P : world acceleration of L5/S1 (N, 2) (m/s²).
    """
    theta, omega, alpha, a_P = _motion(theta, omega, alpha, a_P)
    r = params.com_distance
    phi = theta + params.posture_offset
    e = _axis(phi)
    a_G = a_P + (alpha * r)[:, None] * _perp(e) - (omega**2 * r)[:, None] * e
    return _newton_euler(phi, alpha, r * e, a_G, params)


def trunk_transmissibility(f: np.ndarray, params: LumbarParameters = LumbarParameters()
                           ) -> np.ndarray:
    """``T(j2πf)`` of the biodynamic coupling (module notes), complex."""
    s = 2j * np.pi * np.asarray(f, dtype=float)
    w0 = 2.0 * np.pi * params.trunk_frequency_hz
    damping = 2.0 * params.trunk_damping_ratio * w0
    return (damping * s + w0**2) / (s**2 + damping * s + w0**2)


def transmitted(x: np.ndarray, fs: float, params: LumbarParameters = LumbarParameters(),
                pad_s: float = 2.0) -> np.ndarray:
    """``T`` applied to each column of ``x`` (module notes): exact per frequency bin on the
    record minus its first value, zero-padded by ``pad_s``."""
    x = np.asarray(x, dtype=float)
    first = x[:1]
    return filtered_per_bin(x - first, fs, lambda f: trunk_transmissibility(f, params),
                            pad_s) + first


def biodynamic_compression(
    theta: np.ndarray,
    omega: np.ndarray,
    alpha: np.ndarray,
    offset: tuple[float, float],
    fs: float,
    params: LumbarParameters = LumbarParameters(),
) -> np.ndarray:
    """L5/S1 compression (N) with the upper body on the biodynamic coupling (module notes),
    L5/S1 at ``offset`` (body frame) of a body pitching with θ about a fixed pivot."""
    theta, omega, alpha, _ = _motion(theta, omega, alpha, np.zeros((np.size(theta), 2)))
    r = params.com_distance
    P = _rotate(theta, offset)
    a_P = pivot_point_acceleration(theta, omega, alpha, offset)
    e_rigid = _axis(theta + params.posture_offset)
    G_rigid = P + r * e_rigid
    a_G_rigid = a_P + (alpha * r)[:, None] * _perp(e_rigid) - (omega**2 * r)[:, None] * e_rigid
    moved = transmitted(np.column_stack([G_rigid, a_G_rigid, theta, alpha]), fs, params)
    G, a_G, theta_t, alpha_t = moved[:, 0:2], moved[:, 2:4], moved[:, 4], moved[:, 5]
    return _newton_euler(theta_t + params.posture_offset, alpha_t, G - P, a_G, params)


def static_compression(params: LumbarParameters = LumbarParameters(), theta: float = 0.0) -> float:
    """Compression of a motionless operator on a seat pitched by ``theta`` (N)."""
    z = np.zeros(1)
    return float(compression(z + theta, z, z, np.zeros((1, 2)), params)[0])


def cockpit_compression(
    theta: np.ndarray,
    omega: np.ndarray,
    alpha: np.ndarray,
    params: LumbarParameters = LumbarParameters(),
) -> np.ndarray:
    """Quasi-static compression on the motion seat (pitching about its pivot) from the seat
    command."""
    a_P = pivot_point_acceleration(theta, omega, alpha, params.cockpit_offset)
    return compression(theta, omega, alpha, a_P, params)


def machine_compression(
    q1: np.ndarray,
    dq1: np.ndarray,
    ddq1: np.ndarray,
    seat_point: tuple[float, float],
    params: LumbarParameters = LumbarParameters(),
) -> np.ndarray:
    """Quasi-static compression in the real machine: L5/S1 at the seat point on link 1
    (link-1 frame, ``Machine.seat.point``), link 1 pitching with q1 about the ground pivot
    (models/README.md §2)."""
    a_P = pivot_point_acceleration(q1, dq1, ddq1, seat_point)
    return compression(q1, dq1, ddq1, a_P, params)


@dataclass(frozen=True)
class LumbarSummary:
    """Whole-record lumbar values (N, and the peak's share of the action limit)."""

    static: float
    peak: float
    rms_fluctuation: float
    limit_share: float


def lumbar_summary(
    C: np.ndarray, params: LumbarParameters = LumbarParameters()
) -> LumbarSummary:
    """Peak, r.m.s. fluctuation about the static value (motionless level seat) and the peak's
    share of the NIOSH action limit."""
    C = np.asarray(C, dtype=float)
    static = static_compression(params)
    peak = float(C.max())
    return LumbarSummary(
        static, peak, float(np.sqrt(np.mean((C - static) ** 2))), peak / params.action_limit
    )
