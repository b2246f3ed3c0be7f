"""The bucket force's effect on the seat through the compliant machine (models/README.md §4).

A small-motion model of the whole machine around the measured pose ``q``: the base on the
ground's spring-damper and every actuated joint on its oil column, the valves held over the short
horizon of the response (their commanded flow does not react to the bucket force), driven by the
bucket force's joint torques ``−tau_ex = Jᵀ F`` on all joints:

    M(q) δq̈ + C δq̇ + f = −w_ext · tau_ex,    ḟ = K δq̇
    K = diag(k_b, k_h[2], …, k_h[n]),   C = diag(c_b, c_h[2], …, c_h[n])

``M(q)`` is the decomposition's mass matrix (models/README.md §3); ``f`` the springs' torques. The
springs are written in rate form (``ḟ = K δq̇`` rather than ``f = K δq``) so that a stiffness that
changes while the unit runs (the identified ground) acts on the motion from then on and never
jolts the torque the springs already carry. The response's first entry ``δq̈_1`` is the base's —
the seat's — pitch acceleration caused by the bucket force.

Integrated by the trapezoidal rule, like the base transfer: with ``r = h/2``,

    (M + r C + r² K) δv⁺ = (M − r C − r² K) δv − h f + r (τ⁻ + τ⁺)
    f⁺ = f + r K (δv + δv⁺),   δq̈⁺ = M⁻¹ (τ⁺ − C δv⁺ − f⁺)

State: ``δv``, ``f``, ``τ⁻`` (3n entries).

**The tracks' one-sided contact.** The base's spring is the small-motion limit of the tracks'
contact (:mod:`models.plant.tracks`, the one definition of its law). The drive on joint 1
carries the law's departure from the spring, ``g = M − M_lin``, at the machine's state and at
its twin's without the soil (:func:`ground_residual`): zero while both stand on the whole track
length, so the model is the linear machine above there; evaluated from the state at the start
of the step.

**Where it stops holding.** Near a relief valve's opening the oil column no longer acts as a
spring: the joint stalls against the soil while the valve's flow escapes, so the machine's
motion differs from the motion it would have had without the soil by what did not happen, which
no model driven by the bucket force alone can know. When the soil lifts the tracks far, the
machine bounces on the track's edge, which the model knows only through a noisy ``tau[1]`` and
the steep inverse law. The unit detects both from its own estimates (:func:`beyond_range`): an
actuated joint's torque ``tau[j]`` beyond ``relief_share`` of ``tau_relief[j]``, or the ground's
moment ``tau[1]`` beyond ``lift_share`` of the tracks' kern (:func:`kern_share`: the resultant
of the vertical load ``N = W − F_y`` beyond the middle third of the contact ``track_length``
centred ``track_centre`` ahead of the pivot). There the coupled path cross-fades towards the
measured seat acceleration (the IMU path), which holds whatever the soil does to the stalled or
lifted machine (:func:`blend`), for the share the soil causes: the same check on the twin's
state (``tau − tau_ex`` under ``W``) scales it by one minus the twin's own; it fades back over
``beyond_release`` once the machine is back in range.
"""

from __future__ import annotations

import casadi as ca

from models.fmu.step_model import Variable
from models.fmu.step_model import parameter as _par
from models.machine import Machine
from models.machine_parameters import joint_names, machine_variables
from models.plant.tracks import KERN, LOAD_FLOOR, linear_moment_for, track_moment
from models.vector_layout import VectorView

#: Load-share span over which the cross-fade to the measured seat acceleration runs, above
#: ``relief_share`` (and above ``lift_share`` of the tracks' kern).
BLEND_SPAN = 0.1
#: The machine's actuator parameters the model reads (the plant's names).
OIL_COLUMN_PREFIXES = ("k_h[", "c_h[", "tau_relief[")


def coupled_parameters(machine: Machine) -> tuple[Variable, ...]:
    """``coupled`` and its range limits, the tracks' contact (the machine's ``[base]``), then
    the actuated joints' oil-column stiffness, damping and relief torque (the machine's
    ``[hydraulics]``); all under the plant's names."""
    own = (
        _par("coupled", "1 = the bucket force's source through the small-motion model of the"
             " compliant machine (base and oil columns) instead of the rigid base transfer", 0,
             type_="Boolean"),
        _par("relief_share", "load share of a joint's relief torque above which the coupled"
             " path fades to the measured seat acceleration", 0.85, "1", lo=0.1, hi=1.0),
        _par("lift_share", "share of the tracks' kern (the ground's moment at which an edge"
             " lifts) above which the coupled path fades to the measured seat acceleration",
             1.0, "1", lo=0.1, hi=1e6),
        _par("beyond_release", "time to fade back to the coupled path once the machine is"
             " within the small-motion range again", 1.0, "s", lo=0.005, hi=60),
    )
    columns = tuple(v for v in machine_variables(machine, ("hydraulics",))
                    if v.name.startswith(OIL_COLUMN_PREFIXES))
    return own + machine_variables(machine, ("tracks",)) + columns


def state_size(n: int) -> int:
    """Entries of the coupled model's state: ``δv``, ``f``, ``τ⁻``."""
    return 3 * n


def stiffness_damping(P: VectorView, k_b, c_b, n: int) -> tuple[ca.SX, ca.SX]:
    """The diagonals ``K``, ``C``: the base's ``k_b``, ``c_b``, then the oil columns'."""
    K = ca.vertcat(k_b, P.vector(joint_names("k_h", n, first=2)))
    C = ca.vertcat(c_b, P.vector(joint_names("c_h", n, first=2)))
    return K, C


def machine_weight(P: VectorView, n: int) -> ca.SX:
    """``W = g Σ m_i``: the tracks' vertical load without soil and payload."""
    return P["gravity"] * ca.sum1(P.vector(joint_names("m", n)))


def kern_share(tau1, F_y, P: VectorView, n: int) -> ca.SX:
    """The ground's moment ``tau1`` as a share of the tracks' kern under the load
    ``N = W − F_y``: ``|tau1 − N e| / (N L / 6)``; above 1 an edge of the tracks lifts."""
    load = ca.fmax(machine_weight(P, n) - F_y, LOAD_FLOOR)
    return ca.fabs(tau1 - load * P["track_centre"]) / (KERN * load * P["track_length"])


def linear_ground_moment(tau1, F_y, P: VectorView, n: int) -> ca.SX:
    """The moment of the ground's linear law (the base spring-damper) that gives the ground's
    moment ``tau1`` under the load ``W − F_y``: ``tau1`` itself while the whole track length
    presses on the ground, through the inverse of the one-sided law beyond the kern."""
    load = ca.fmax(machine_weight(P, n) - F_y, LOAD_FLOOR)
    return ca.if_else(kern_share(tau1, F_y, P, n) <= 1.0, tau1,
                      linear_moment_for(tau1, load, P["track_length"], P["track_centre"]))


def ground_residual(tau1, F_y, base_spring, base_rate, c_b, P: VectorView, n: int) -> ca.SX:
    """The ground's moment on the soil's deflection beyond its linear law (module docstring):
    ``g(run) − g(twin)``, ``g = M − M_lin`` the one-sided contact's departure from the spring.

    The run's linear moment comes from the unit's estimate of the ground's moment ``tau1``
    under the load ``W − F_y`` (the inverse law); the twin's state is the run's less the
    model's deflection, ``M_lin + f_1 + c_b δq̇_1`` under the load ``W`` (``f_1`` the base
    spring's torque in the model, ``k_b δq_1`` on a ground that has not changed). Zero while both
    stand on the whole track length."""
    length, centre = P["track_length"], P["track_centre"]
    weight = machine_weight(P, n)
    run_linear = linear_ground_moment(tau1, F_y, P, n)
    twin_linear = run_linear + base_spring + c_b * base_rate
    twin_moment, _ = track_moment(twin_linear, weight, length, centre)
    twin_kern = ca.fabs(twin_linear - weight * centre) / (weight * length)
    twin_departure = ca.if_else(twin_kern <= KERN, 0.0, twin_moment - twin_linear)
    return (tau1 - run_linear) - twin_departure


def rest_state(drive: ca.SX) -> ca.SX:
    """The model at rest under a constant ``drive``: the springs carry it, ``f = τ``, ``δv = 0``."""
    return ca.vertcat(ca.SX.zeros(drive.numel()), drive, drive)


def coupled_step(state: ca.SX, drive: ca.SX, M: ca.SX, K: ca.SX, C: ca.SX, h: float):
    """One trapezoidal step (module docstring); returns ``(δq̈_1, state_next)``."""
    n = drive.numel()
    dv, spring, drive_prev = state[:n], state[n : 2 * n], state[2 * n :]
    r = 0.5 * h
    lhs = M + ca.diag(r * C + r * r * K)
    rhs = M @ dv - (r * C + r * r * K) * dv - h * spring + r * (drive_prev + drive)
    dv_next = ca.solve(lhs, rhs)
    spring_next = spring + r * K * (dv + dv_next)
    acceleration = ca.solve(M, drive - C * dv_next - spring_next)
    return acceleration[0], ca.vertcat(dv_next, spring_next, drive)


def beyond_range(tau: ca.SX, F_y, P: VectorView, n: int) -> ca.SX:
    """How far the machine is beyond the small-motion range, 0 (within) … 1 (fully beyond).

    The larger of the actuated joints' load shares ``|tau[j]| / tau_relief[j]`` above
    ``relief_share`` and the ground moment's share of the tracks' kern above ``lift_share``,
    ``|tau[1] − N e| / (N L / 6)`` with ``N = g Σ m_i − F_y``, each over ``BLEND_SPAN``.
    """
    relief = P.vector(joint_names("tau_relief", n, first=2))
    share = ca.mmax(ca.fabs(tau[1:]) / relief) if n > 1 else ca.SX(0.0)
    joints = (share - P["relief_share"]) / BLEND_SPAN
    lift = (kern_share(tau[0], F_y, P, n) - P["lift_share"]) / BLEND_SPAN
    return ca.fmin(ca.fmax(ca.fmax(joints, lift), 0.0), 1.0)


def blend(previous, target, release, h: float):
    """The cross-fade weight: follows ``target`` up at once, down over ``release`` seconds."""
    return ca.if_else(target >= previous, target, ca.fmax(target, previous - h / release))
