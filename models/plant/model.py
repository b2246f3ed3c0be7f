"""The excavator plant as a co-simulation unit: ``ExcavatorPlant`` (models/README.md §6).

The chain of :mod:`models.mechanics.chain` run forward in time. Its equations of motion come from
the same link Lagrangians as the decomposition: ``tau(q, q̇, q̈, F)`` of
:func:`models.mechanics.decomposition.decomposition_expressions` is linear in ``q̈``, so

    M(q) q̈ = τ_joint − tau(q, q̇, 0, F),    M = ∂tau/∂q̈

with ``τ_joint[1]`` the ground's moment on the base (the base spring-damper of models/README.md
§4 as the small-motion limit of a one-sided track contact, :mod:`models.plant.tracks`) and
``τ_joint[j]`` the hydraulic actuators of :mod:`models.plant.hydraulics` (j = 2..n). The soil of
:mod:`models.plant.soil` gives the force ``F`` on the bucket tip. The payload's mass rides on
the bucket link (``payload_on_link = 1``, the default: its weight and inertia enter through the
same Lagrangian) or, with ``payload_on_link = 0``, its weight acts on the tip.

The force the plant *reports* (``true_F_*``, and the estimate ``F_*``) is what a pressure-based
estimate sees: the soil's force plus the payload's weight and inertial reaction
``m_p (g − a_p)`` (``a_p`` the acceleration of the payload's mass centre), as one force at the
tip, because the seat unit's model carries no payload. That leaves out the couple of the
payload's offset from the tip, ``(p_p − p_tip) × m_p (g − a_p)``: a few kN·m with a full bucket.

``soil_on = 0`` switches the soil off (no contact, no cutting, no filling, the payload carried
as nothing): the counterfactual twin of models/README.md §6, which the harness runs beside
every plant run from the same initial state, fed the run's valve commands.

A non-finite input is replaced by the last good one (``status`` 1 on that step), so one NaN
never reaches the state; a step whose end state or any output would leave the finite range
(parameters whose dynamics the fixed sub-step cannot resolve) keeps the state it started from
and reports that state's outputs (``status`` 2, :func:`_held`). Every parameter declares its
domain (a range; ``seed`` an Integer, the switches Booleans), which the FMU enforces when it is
set.

Integration: classical RK4 with a fixed internal sub-step ``h = step_size / substeps``
(default 0.5 ms, ten sub-steps per 5 ms step) with the operator's command held over the step.
The stiffest dynamics it carries, from the rate Jacobian's eigenvalues along the shipped
scenarios: the cutting force's velocity regularisation on a bucket stalled deep in clay and the
bucket's oil column on hard ground (models/README.md §6 gives the figures).
Halving h changes the 200 Hz outputs by < 2e-5 of their range (tests/models/plant/test_plant.py).

Outputs are sampled at the end of each step from the end state. The truth acceleration
``true_ddq`` is the equations of motion evaluated at that state: the command enters only the
valve's rate, never ``q̈`` directly, so this is the trajectory's own acceleration, continuous
across steps, not an integrator's stage value.

State ``x`` (see :func:`plant_state_layout`): ``q``, ``q̇`` (n each), valve velocity ``v`` and oil
column deflection ``s`` (n − 1 each), payload mass (these five RK4-integrated), the force
estimate's and the inclinometer's lags (their outputs and the inputs last seen), the last good
input (n − 1) and the noise generator's state (:mod:`models.plant.sensors`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from models.fmu.step_model import StepModel, Terminal, Variable, VarType, parameter
from models.machine import Machine, MachineFileError
from models.machine_parameters import (
    BUCKET_CAPACITY_RANGE,
    FASTEST_MODE_HZ,
    chain_vector,
    joint_names,
    machine_variables,
    spring_ranges,
)
from models.mechanics.chain import ChainParameters, joint_positions, rotation, tip_position
from models.mechanics.decomposition import decomposition_expressions
from models.plant.hydraulics import (
    actuator_torque,
    inverse_saturation,
    relief_flow,
    valve_rate,
)
from models.plant.sensors import (
    INTEGER_NOISE_FIELDS,
    NOISE_FIELDS,
    NOISE_RANGES,
    SENSOR_LAG_SIZE,
    SensorNoise,
    gaussians,
    lag_coefficients,
    lagged_sample,
    seed_state,
    sensor_lag_layout,
)
from models.plant.soil import SOIL_FIELDS, SOIL_RANGES, Soil, tip_soil
from models.plant.tracks import linear_moment_for, track_moment
from models.sampling import STEP_SIZE
from models.seat_filter import FINITE_LIMIT
from models.sensor_terminals import sensor_terminals
from models.vector_layout import VectorLayout

DEFAULT_SUBSTEPS = 10
#: The plant's event flags (Boolean outputs), which are also the kinds of its events.
EVENT_KINDS = ("ground_contact", "dump")
#: Outflow (kg/s) above which the plant reports ``dump``.
DUMP_FLOW_MIN = 5.0
#: Outflow rate per kilogram of payload and radian past the dump angle (1/(s·rad)).
DEFAULT_DUMP_RATE = 12.0
#: Fixed-point iterations of the base's static deflection in ``init``.
EQUILIBRIUM_ITERATIONS = 8
#: ``status``: a non-finite input was replaced by the last good one on this step.
STATUS_INPUT_HELD = 1
#: ``status``: the step's end state or an output would have left the finite range (parameters
#: whose dynamics the fixed sub-step cannot resolve, e.g. a valve lag below about 0.2 ms): the
#: state the step started from was held.
STATUS_STATE_HELD = 2
#: Signal-table columns of plant outputs whose FMU name is taken by the seat unit's outputs.
SIGNAL_COLUMNS = {"status": "plant_status"}
#: Declared ranges (FMU min, max) of the plant's own parameters; those of the machine's are in
#: :mod:`models.machine_parameters`, the soil's and the sensors' beside their fields.
#: ``dump_rate``: up to a bucket emptied within milliseconds.
DUMP_RATE_RANGE = (0.0, 1e3)
#: ``q_init[j]`` (rad): the declared range of the joint limits ``q_min``, ``q_max``.
ANGLE_RANGE = (-10.0, 10.0)
#: ``payload_c`` (m): the declared range of the links' mass centres.
LENGTH_RANGE = (-100.0, 100.0)


def plant_state_layout(n: int) -> VectorLayout:
    """The parts of the plant's state ``x`` (n links); those before ``sensor_lag`` are
    integrated by RK4."""
    layout = VectorLayout()
    layout.add("q", n)
    layout.add("dq", n)
    layout.add("v", n - 1)
    layout.add("s", n - 1)
    layout.add("payload")
    layout.add("sensor_lag", SENSOR_LAG_SIZE)
    layout.add("held", n - 1)
    layout.add("rng")
    return layout


def plant_constants_layout() -> VectorLayout:
    """The plant's constants ``c`` (from its parameters alone, by ``init``): the internal
    sub-step ``h`` (informational: the sub-step count is compiled into ``step``) and the force
    estimate's and the inclinometer's :func:`models.plant.sensors.lag_coefficients`."""
    layout = VectorLayout()
    layout.add("substep")
    layout.add("force_lag", 2)
    layout.add("tilt_lag", 2)
    return layout


def integrated_size(layout: VectorLayout) -> int:
    """Entries of ``x`` the RK4 integrator carries: everything before the sensors' lags
    (which are stepped exactly once per step, :func:`_outputs`)."""
    return layout.slices["sensor_lag"].start


class _Table:
    """The parameter vector ``p``: its FMU variables in order, and its entries by name."""

    def __init__(self, variables: list[Variable]) -> None:
        self.variables = tuple(variables)
        self.p = ca.SX.sym("p", len(self.variables))
        self.by_name = VectorLayout.of_names(v.name for v in self.variables).view(self.p)

    def joints(self, prefix: str, n: int) -> ca.SX:
        """``prefix[2] … prefix[n]``: one entry per actuated joint."""
        return self.by_name.vector(joint_names(prefix, n, first=2))


def _joint_names(machine: Machine) -> list[str]:
    return [link.name for link in machine.links]


#: ``payload_init``'s range (kg): up to the largest declared bucket (``bucket_capacity``'s
#: max) full of the densest declared soil (``soil_density``'s max).
PAYLOAD_RANGE = (0.0, BUCKET_CAPACITY_RANGE[1] * SOIL_RANGES["density"][1])


def _spring_field(machine: Machine, name: str) -> str:
    """Where the machine file holds the spring or damper ``name`` of :func:`spring_ranges`."""
    if name in ("k_b", "c_b"):
        return f"[base] {name}"
    j = int(name[4:-1])
    key = "stiffness" if name.startswith("k_") else "damping"
    return f"[hydraulics] {key}, entry {j - 1} ({machine.links[j - 1].name}, the plant's {name})"


def _check_springs(machine: Machine, variables: list[Variable]) -> None:
    """A :class:`MachineFileError` for a machine whose own spring or damper (the start value of
    its variable among ``variables``) is beyond
    :func:`~models.machine_parameters.spring_ranges`: the plant's sub-step would not resolve
    it."""
    ranges = spring_ranges(machine)
    for v in variables:
        if v.name in ranges and not ranges[v.name][0] <= v.start <= ranges[v.name][1]:
            raise MachineFileError(
                f"{machine.source}: {_spring_field(machine, v.name)} = {v.start:g} {v.unit} is"
                f" beyond what the plant's fixed sub-step resolves: expected at most"
                f" {ranges[v.name][1]:g} ({FASTEST_MODE_HZ:g} Hz for that link alone)")


def _declare_parameters(machine: Machine) -> _Table:
    n = machine.n
    names = _joint_names(machine)
    out = list(machine_variables(machine, ("chain", "base", "base_rest", "tracks", "hydraulics",
                                           "bucket")))
    _check_springs(machine, out)

    def add(name: str, start: float, unit: str | None, description: str,
            limits: tuple[float, float] | None = None, type_: VarType = "Real") -> None:
        low, high = limits or (None, None)
        out.append(parameter(name, description, start, unit, low, high, type_=type_))

    add("dump_rate", DEFAULT_DUMP_RATE, "1/(s.rad)",
        "outflow per kilogram of payload and radian past the dump angle", DUMP_RATE_RANGE)
    soil = Soil()
    for field, (unit, description) in SOIL_FIELDS.items():
        add(f"soil_{field}", getattr(soil, field), unit, description, SOIL_RANGES[field])
    add("soil_on", 1.0, None, "1: the soil acts; 0: no contact, no cutting, no filling, no"
        " payload (the counterfactual twin)", type_="Boolean")
    noise = SensorNoise()
    for field, (name, unit, description) in NOISE_FIELDS.items():
        add(name, getattr(noise, field), unit, description, NOISE_RANGES[field],
            "Integer" if field in INTEGER_NOISE_FIELDS else "Real")
    out += machine_variables(machine, ("inclinometer",))
    for j in range(1, n):
        add(f"q_init[{j + 1}]", machine.base.q_nominal[j], "rad",
            f"{names[j]}: initial joint angle (the plant starts at rest there)", ANGLE_RANGE)
    add("payload_init", 0.0, "kg", "initial payload in the bucket", PAYLOAD_RANGE)
    add("payload_on_link", 1.0, None,
        "1: the payload's mass rides on the bucket link (weight and inertia through the"
        " chain); 0: its weight acts on the tip", type_="Boolean")
    for axis in (0, 1):
        add(f"payload_c[{axis + 1}]", machine.links[-1].c[axis], "m",
            f"payload's mass centre in the bucket frame, component {axis + 1}", LENGTH_RANGE)
    return _Table(out)


def _loaded_chain(table: _Table, mass: ca.SX, centre: ca.SX, n: int) -> ca.SX:
    """The chain's parameter vector with a point mass ``mass`` at ``centre`` (bucket frame) on
    link n: ``m' = m + μ``, ``c' = (m c + μ c_p)/m'``, ``I' = I + m|c − c'|² + μ|c_p − c'|²``."""
    P = table.by_name
    m, inertia = P[f"m[{n}]"], P[f"I[{n}]"]
    c = P.vector([f"c_x[{n}]", f"c_y[{n}]"])
    m_new = m + mass
    c_new = (m * c + mass * centre) / m_new
    loaded = {
        f"m[{n}]": m_new,
        f"c_x[{n}]": c_new[0],
        f"c_y[{n}]": c_new[1],
        f"I[{n}]": inertia + m * ca.sumsqr(c - c_new) + mass * ca.sumsqr(centre - c_new),
    }
    return chain_vector(lambda name: loaded[name] if name in loaded else P[name], n)


def _bucket_point(q: ca.SX, chain: ChainParameters, point: ca.SX) -> ca.SX:
    """A point given in the bucket's (link n's) frame, in the world frame."""
    return joint_positions(q, chain)[-2] + rotation(ca.sum1(q)) @ point


def _inclinometer(q: ca.SX, dq: ca.SX, ddq: ca.SX, r: ca.SX, gravity: ca.SX) -> ca.SX:
    """A pendulum inclinometer at ``r`` on link 1: the angle of the specific force in the
    base's frame, ``atan2(f_x, f_y)`` with ``f = R(−q_1)(a + g ŷ)`` — the tilt plus the
    horizontal acceleration over g for small angles."""
    a_x = -ddq[0] * r[1] - dq[0] ** 2 * r[0]
    a_y = ddq[0] * r[0] - dq[0] ** 2 * r[1]
    return ca.atan2(gravity * ca.sin(q[0]) + a_x, gravity * ca.cos(q[0]) + a_y)


@dataclass(frozen=True)
class PlantFunctions:
    """The plant's CasADi functions (all with the parameter vector ``p`` of the table)."""

    machine: Machine
    substeps: int
    table: _Table
    rates: ca.Function
    """``rates(z, u, p) -> (zdot, ddq, F, F_soil, tau, depth, outflow, load, contact)``; z the
    integrated state, F the reported force, tau the ground's and actuators' torques, load the
    ground's vertical load on the tracks and contact their share of length on the ground."""
    statics: ca.Function
    """``statics(q, payload, p) -> τ``: joint torques holding the chain and payload at rest."""


@cache
def plant_functions(machine: Machine, substeps: int = DEFAULT_SUBSTEPS) -> PlantFunctions:
    """Build the plant's rate function for a machine (cached per machine and sub-step count)."""
    n = machine.n
    e = decomposition_expressions(n)
    tau_of = ca.Function("tau_of", [e.q, e.dq, e.ddq, e.F, e.params.p], [e.tau])
    mass_of = ca.Function("mass_of", [e.q, e.params.p], [e.M])
    centre_symbol = ca.SX.sym("centre", 2)
    point = _bucket_point(e.q, e.params, centre_symbol)
    point_of = ca.Function("bucket_point_of", [e.q, e.params.p, centre_symbol],
                           [point, ca.jacobian(point, e.q)])
    tip_of = ca.Function("tip_of", [e.q, e.params.p], [tip_position(e.q, e.params), e.J])
    t = _declare_parameters(machine)
    p = t.p
    P = t.by_name
    chain_p = chain_vector(lambda name: P[name], n)
    lay = plant_state_layout(n)
    Z = lay.view(ca.SX.sym("z", integrated_size(lay)))
    z = Z.values
    u = ca.SX.sym("u", n - 1)
    q, dq = Z["q"], Z["dq"]
    v, s = Z["v"], Z["s"]
    payload = Z["payload"]
    gravity = P["gravity"]

    tip, J = tip_of(q, chain_p)
    tip_velocity = J @ dq
    soil = {field: P[f"soil_{field}"] for field in SOIL_FIELDS}
    bucket = {key: P[f"bucket_{key}"] for key in ("width", "capacity")}
    bucket |= {"dump_angle": P["dump_angle"], "dump_rate": P["dump_rate"]}
    soil_on = P["soil_on"]
    contact = tip_soil(tip, tip_velocity, ca.sum1(q), payload, soil, bucket)
    carried = soil_on * payload
    on_link = P["payload_on_link"]
    centre = ca.vertcat(P["payload_c[1]"], P["payload_c[2]"])
    F_soil = soil_on * contact.force
    F = F_soil + ca.vertcat(0.0, -(1.0 - on_link) * carried * gravity)
    loaded = _loaded_chain(t, on_link * carried, centre, n)

    k, c = t.joints("k_h", n), t.joints("c_h", n)
    relief = t.joints("tau_relief", n)
    torque, pressure = actuator_torque(s, v, dq[1:], k, c, relief)
    linear_base = -P["k_b"] * (q[0] - P["q1_rest"]) - P["c_b"] * dq[0]
    masses = ca.sum1(P.vector(joint_names("m", n)))
    load = gravity * (masses + carried) - F[1]
    tau_base, track_contact = track_moment(linear_base, load, P["track_length"],
                                           P["track_centre"])
    tau_joint = ca.vertcat(tau_base, torque)
    bias = tau_of(q, dq, ca.SX.zeros(n), F, loaded)
    ddq = ca.solve(mass_of(q, loaded), tau_joint - bias)
    _, J_p = point_of(q, chain_p, centre)
    accel_p = J_p @ ddq + ca.jacobian(J_p @ dq, q) @ dq
    reaction = on_link * carried * (ca.vertcat(0.0, -gravity) - accel_p)
    F_reported = F + reaction
    dv = valve_rate(u, v, t.joints("rate_max", n), t.joints("valve_lag", n))
    ds = v - dq[1:] - relief_flow(pressure, k, relief, P["relief_time"])
    dpayload = soil_on * (contact.fill_rate - contact.outflow_rate)
    zdot = ca.vertcat(dq, ddq, dv, ds, dpayload)
    outflow = soil_on * contact.outflow_rate
    rates = ca.Function(
        "plant_rates", [z, u, p],
        [zdot, ddq, F_reported, F_soil, tau_joint, contact.depth, outflow, load, track_contact],
        ["z", "u", "p"],
        ["zdot", "ddq", "F", "F_soil", "tau", "depth", "outflow", "load", "contact"],
    )
    qs = ca.SX.sym("q", n)
    m_p = ca.SX.sym("payload")
    weight = ca.vertcat(0.0, -(1.0 - on_link) * m_p * gravity)
    statics = ca.Function(
        "plant_statics", [qs, m_p, p],
        [tau_of(qs, ca.SX.zeros(n), ca.SX.zeros(n), weight,
                _loaded_chain(t, on_link * m_p, centre, n))],
    )
    return PlantFunctions(machine, substeps, t, rates, statics)


def _rk4(f: PlantFunctions) -> ca.Function:
    """One classical RK4 sub-step of the integrated state, the command held."""
    z = ca.SX.sym("z", integrated_size(plant_state_layout(f.machine.n)))
    u = ca.SX.sym("u", f.machine.n - 1)
    p = f.table.p
    h = STEP_SIZE / f.substeps
    k1 = f.rates(z, u, p)[0]
    k2 = f.rates(z + 0.5 * h * k1, u, p)[0]
    k3 = f.rates(z + 0.5 * h * k2, u, p)[0]
    k4 = f.rates(z + h * k3, u, p)[0]
    return ca.Function("plant_rk4", [z, u, p], [z + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)])


def output_names(n: int) -> list[str]:
    """Names of the plant's outputs (FMU variables) in ``y`` order."""
    joints = range(1, n + 1)
    return (
        [f"q{k}" for k in joints] + ["F_x", "F_y", "omega_seat"]
        + [f"true_q{k}" for k in joints] + [f"true_dq{k}" for k in joints]
        + [f"true_ddq{k}" for k in joints] + [f"true_tau{k}" for k in joints]
        + ["true_F_x", "true_F_y", "true_F_soil_x", "true_F_soil_y", "true_payload",
           "true_depth", "true_ground_load", "true_track_contact", *EVENT_KINDS, "status"]
    )


def output_columns(n: int) -> list[str]:
    """The plant's outputs as signal-table columns (harness/README.md): :func:`output_names`, with
    the plant's ``status`` as ``plant_status`` beside the seat unit's."""
    return [SIGNAL_COLUMNS.get(name, name) for name in output_names(n)]


def _output_variables(machine: Machine) -> tuple[Variable, ...]:
    n = machine.n
    names = _joint_names(machine)
    out: list[Variable] = []
    for k in range(n):
        what = ("base pitch inclinometer (pendulum: tilt plus horizontal acceleration over g)"
                if k == 0 else "joint encoder")
        out.append(Variable(f"q{k + 1}", "output", f"{names[k]}: {what} (noisy)", "rad"))
    out += [
        Variable("F_x", "output", "bucket force estimate, x (lagged, biased, noisy; soil and"
                 " payload)", "N"),
        Variable("F_y", "output", "bucket force estimate, y (lagged, biased, noisy; soil and"
                 " payload)", "N"),
        Variable("omega_seat", "output", "seat IMU pitch rate (noise and bias)", "rad/s"),
    ]
    for prefix, unit, what in (
        ("true_q", "rad", "joint angle"),
        ("true_dq", "rad/s", "joint rate"),
        ("true_ddq", "rad/s2", "joint acceleration (the trajectory's own)"),
        ("true_tau", "N.m", "joint torque applied by the ground or the actuator"),
    ):
        out += [Variable(f"{prefix}{k + 1}", "output", f"{names[k]}: true {what}", unit)
                for k in range(n)]
    out += [
        Variable("true_F_x", "output", "true force on the bucket tip from soil and payload"
                 " (weight and inertial reaction), x", "N"),
        Variable("true_F_y", "output", "true force on the bucket tip from soil and payload"
                 " (weight and inertial reaction), y", "N"),
        Variable("true_F_soil_x", "output", "true force of the soil alone on the bucket tip, x",
                 "N"),
        Variable("true_F_soil_y", "output", "true force of the soil alone on the bucket tip, y",
                 "N"),
        Variable("true_payload", "output", "soil mass in the bucket", "kg"),
        Variable("true_depth", "output", "tip depth below the ground line (negative above)", "m"),
        Variable("true_ground_load", "output", "vertical load of the tracks on the ground"
                 " (quasi-static)", "N"),
        Variable("true_track_contact", "output", "share of the track length pressing on the"
                 " ground (1: all of it)", "1"),
        Variable("ground_contact", "output", "the bucket tip is below the ground line",
                 type="Boolean"),
        Variable("dump", "output", f"soil flows out of the bucket (more than {DUMP_FLOW_MIN}"
                 " kg/s)", type="Boolean"),
        Variable("status", "output", f"0 ok; bits: {STATUS_INPUT_HELD} a non-finite input was"
                 f" replaced by the last good one on this step, {STATUS_STATE_HELD} the"
                 " step's state or outputs would have left the finite range (parameters whose"
                 " dynamics the fixed sub-step cannot resolve) and the state it started from"
                 " was held", type="Integer"),
    ]
    return tuple(out)


def _outputs(f: PlantFunctions) -> ca.Function:
    """``outputs(z, lag, r, status, p, c) -> (y, lag_next, r_next)``: sensors and truth at the
    integrated state z, the force estimate's and the inclinometer's lags stepped.

    Each lag is the exact solution of ``T·l̇ = v − l`` over the step for its input linear
    between the step's ends (the force is evaluated once per step, not in every RK4 stage; the
    start's input is carried in ``lag``), so each sensor is a time constant late, as its
    description says, not the half step earlier that the end's value held would make it. The
    inclinometer's lag filters its noise too (a sensor's own low-pass); the force estimate's
    noise comes after its lag."""
    n = f.machine.n
    lay = plant_state_layout(n)
    P = f.table.by_name
    p = f.table.p
    z = ca.SX.sym("z", integrated_size(lay))
    lag = ca.SX.sym("lag", SENSOR_LAG_SIZE)
    r = ca.SX.sym("r")
    status = ca.SX.sym("status")
    c = ca.SX.sym("c", plant_constants_layout().size)
    C = plant_constants_layout().view(c)
    _, ddq, F, F_soil, tau, depth, outflow, load, contact = f.rates(z, ca.SX.zeros(n - 1), p)
    L = sensor_lag_layout().view(lag)
    force = lagged_sample(L["force"], L["force_last"], F, C["force_lag"])
    noise, r_next = gaussians(r, n + 3)
    Z = lay.view(z)
    q, dq = Z["q"], Z["dq"]
    mount = ca.vertcat(P["inclinometer[1]"], P["inclinometer[2]"])
    tilt = _inclinometer(q, dq, ddq, mount, P["gravity"])
    angles = [tilt] + [q[k] for k in range(1, n)]
    sigma_q = [P["sigma_inclinometer"]] + [P["sigma_encoder"]] * (n - 1)
    q_meas = [angles[k] + sigma_q[k] * noise[k] for k in range(n)]
    reading = q_meas[0]
    q_meas[0] = lagged_sample(L["tilt"], L["tilt_last"], reading, C["tilt_lag"])
    y = ca.vertcat(
        *q_meas,
        force[0] + P["force_bias_x"] + P["sigma_force"] * noise[n],
        force[1] + P["force_bias_y"] + P["sigma_force"] * noise[n + 1],
        dq[0] + P["imu_bias"] + P["sigma_imu"] * noise[n + 2],
        q, dq, ddq, tau, F, F_soil, Z["payload"], depth, load, contact,
        ca.if_else(depth > 0.0, 1.0, 0.0),
        ca.if_else(outflow > DUMP_FLOW_MIN, 1.0, 0.0),
        status,
    )
    return ca.Function("plant_outputs", [z, lag, r, status, p, c],
                       [y, sensor_lag_layout().assemble({"force": force, "force_last": F,
                                                         "tilt": q_meas[0],
                                                         "tilt_last": reading}), r_next])


def _init(f: PlantFunctions) -> ca.Function:
    """``init(p) -> (x0, c)``: at rest at ``q_init`` with the base and oil columns preloaded.

    ``q_1`` solves ``M_ground(q_1) = G_1(q)`` (the ground's moment holding the machine's
    gravity torque about the pivot, through the inverse of the tracks' one-sided law) by
    fixed-point iteration: the gravity stiffness is about 1 % of k_b, so eight iterations
    reach round-off. Each oil column holds its joint's static torque through the inverse relief
    saturation. ``soil_on`` does not enter: the twin starts from the run's state. ``c``: the
    constants of :func:`plant_constants_layout`.
    """
    n = f.machine.n
    lay = plant_state_layout(n)
    P = f.table.by_name
    p = f.table.p
    payload = P["payload_init"]
    masses = ca.sum1(P.vector(joint_names("m", n)))
    load = P["gravity"] * (masses + payload)
    q_rest = ca.vertcat(P["q1_rest"], f.table.joints("q_init", n))
    q1 = P["q1_rest"]
    for _ in range(EQUILIBRIUM_ITERATIONS):
        q = ca.vertcat(q1, q_rest[1:])
        linear = linear_moment_for(f.statics(q, payload, p)[0], load, P["track_length"],
                                   P["track_centre"])
        q1 = P["q1_rest"] - linear / P["k_b"]
    q = ca.vertcat(q1, q_rest[1:])
    held = f.statics(q, payload, p)[1:]
    relief = f.table.joints("tau_relief", n)
    ratio = ca.fmin(ca.fmax(held / relief, -0.999), 0.999)
    pressure = inverse_saturation(ratio)
    s = pressure * relief / f.table.joints("k_h", n)
    rest_force = ca.vertcat(0.0, -payload * P["gravity"])
    x0 = lay.assemble({
        "q": q,
        "s": s,
        "payload": payload,
        "sensor_lag": sensor_lag_layout().assemble({
            "force": rest_force, "force_last": rest_force, "tilt": q1, "tilt_last": q1}),
        "rng": seed_state(P["seed"]),
    })
    c = plant_constants_layout().assemble({
        "substep": STEP_SIZE / f.substeps,
        "force_lag": lag_coefficients(P["force_lag"]),
        "tilt_lag": lag_coefficients(P["inclinometer_lag"]),
    })
    return ca.Function("plant_init", [p], [x0, c], ["p"], ["x0", "c"])


def _bounded(v: ca.SX) -> list[ca.SX]:
    """Per entry of ``v``: 1 when it is finite and within ``FINITE_LIMIT``."""
    return [ca.fabs(v[i]) <= FINITE_LIMIT for i in range(v.numel())]


def _all(flags: list[ca.SX]) -> ca.SX:
    flag = flags[0]
    for other in flags[1:]:
        flag = ca.logic_and(flag, other)
    return flag


def _bounded_or(v: ca.SX, fallback: ca.SX) -> ca.SX:
    """``v`` with each entry that is not within ``FINITE_LIMIT`` replaced by ``fallback``'s."""
    bounded = _bounded(v)
    return ca.vertcat(*[ca.if_else(bounded[i], v[i], fallback[i]) for i in range(v.numel())])


def _held_input(u: ca.SX, held: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The input with each non-finite entry replaced by the last good one, and the status."""
    return _bounded_or(u, held), ca.if_else(_all(_bounded(u)), 0.0, float(STATUS_INPUT_HELD))


def _in_range(f: PlantFunctions) -> ca.Function:
    """``in_range(z, y, lag)``: 1 when every entry of the step's end (state, outputs, sensor
    lags) is within ``FINITE_LIMIT``."""
    n_z = integrated_size(plant_state_layout(f.machine.n))
    parts = [ca.SX.sym(name, size) for name, size in
             (("z", n_z), ("y", len(output_names(f.machine.n))), ("lag", SENSOR_LAG_SIZE))]
    return ca.Function("plant_in_range", parts, [_all(_bounded(ca.vertcat(*parts)))])


def _held(outputs: ca.Function, start, lag, r, status, p, c):
    """The state the step started from, its outputs (``status`` bit 2) and its sensor lags: what
    a step reports that would leave the finite range.

    The held outputs are within the range whenever the start was a step's end (checked then);
    an entry that is not (a start never checked: the initial state, or a restored one, of
    parameters whose dynamics the fixed sub-step cannot resolve) reads 0 for an output and the
    start's for the lag."""
    y_held, lag_held, _ = outputs(start, lag, r, status + float(STATUS_STATE_HELD), p, c)
    n_y = y_held.numel()
    v = ca.SX.sym("v", n_y + SENSOR_LAG_SIZE)
    fallback = ca.SX.sym("fallback", n_y + SENSOR_LAG_SIZE)
    bounded_or = ca.Function("plant_bounded_or", [v, fallback], [_bounded_or(v, fallback)])
    held = bounded_or(ca.vertcat(y_held, lag_held), ca.vertcat(ca.MX.zeros(n_y), lag))
    return start, held[:n_y], held[n_y:]


def _step(f: PlantFunctions) -> ca.Function:
    """``step(x, u, p, c) -> (x_next, y)``: the input checked, ``substeps`` RK4 sub-steps, the
    sensors' lags, then the outputs; the state held (:func:`_held`) when the state or
    any output would leave the finite range."""
    n = f.machine.n
    lay = plant_state_layout(n)
    x = ca.MX.sym("x", lay.size)
    u = ca.MX.sym("u", n - 1)
    p = ca.MX.sym("p", f.table.p.numel())
    c = ca.MX.sym("c", plant_constants_layout().size)
    u_s, held_s = ca.SX.sym("u", n - 1), ca.SX.sym("held", n - 1)
    checked = ca.Function("plant_input", [u_s, held_s], list(_held_input(u_s, held_s)))
    good, status = checked(u, x[lay.slices["held"]])
    rk4 = _rk4(f)
    start = x[: integrated_size(lay)]
    z = start
    for _ in range(f.substeps):
        z = rk4(z, good, p)
    lag, r = x[lay.slices["sensor_lag"]], x[lay.index("rng")]
    outputs = _outputs(f)
    y, lag_next, r_next = outputs(z, lag, r, status, p, c)
    ok = _in_range(f)(z, y, lag_next)
    held = _held(outputs, start, lag, r, status, p, c)
    z, y, lag_next = (ca.if_else(ok, kept, instead)
                      for kept, instead in zip((z, y, lag_next), held, strict=True))
    return ca.Function(
        "plant_step", [x, u, p, c], [ca.vertcat(z, lag_next, good, r_next), y],
        ["x", "u", "p", "c"], ["x_next", "y"],
    )


def plant_terminals(n: int, inputs: tuple[Variable, ...], outputs: tuple[Variable, ...]
                    ) -> tuple[Terminal, ...]:
    """FMI 3.0 terminals: the valve commands in, the sensor signals (the first n + 3 outputs)
    out (:mod:`models.sensor_terminals`)."""
    valves = Terminal("valve_commands", "salient-seat.valve_commands",
                      "operator's joint velocity commands u2..un (rad/s)",
                      tuple((f"u{j}", v.name) for j, v in enumerate(inputs, start=2)))
    return (valves, *sensor_terminals(outputs[:n + 3]))


def plant_model(machine: Machine, substeps: int = DEFAULT_SUBSTEPS) -> StepModel:
    """The ``ExcavatorPlant`` co-simulation unit for a machine (module docstring)."""
    if machine.n < 2:
        raise ValueError(f"{machine.source}: the plant needs at least one actuated joint")
    f = plant_functions(machine, substeps)
    names = _joint_names(machine)
    inputs = tuple(
        Variable(f"u[{j + 1}]", "input", f"{names[j]}: operator's joint velocity command",
                 "rad/s", start=0.0)
        for j in range(1, machine.n)
    )
    outputs = _output_variables(machine)
    return StepModel(
        identifier="ExcavatorPlant",
        description=f"Hydraulic excavator plant ({machine.name}): chain, base compliance,"
        " hydraulic actuators, soil and sensors",
        step_size=STEP_SIZE,
        init=_init(f),
        step=_step(f),
        inputs=inputs,
        outputs=outputs,
        parameters=tuple(f.table.variables),
        terminals=plant_terminals(machine.n, inputs, outputs),
    )


@dataclass(frozen=True)
class Mode:
    """One oscillatory mode of the plant linearised at rest: frequency, damping, dominant joint."""

    frequency_hz: float
    damping_ratio: float
    joint: int


def plant_modes(machine: Machine, p: np.ndarray | None = None) -> list[Mode]:
    """The plant's oscillatory modes at rest at ``q_init`` (valves closed, soil not touched).

    The rate function is linearised by automatic differentiation at ``init``'s state; each
    complex eigenvalue pair is one mode, attributed to the joint with the largest angle
    amplitude in its eigenvector (``joint``; 1 is the base). Sorted by frequency; numerically
    zero frequencies (< 0.01 Hz) are left out.
    """
    model = plant_model(machine)
    f = plant_functions(machine)
    p = model.default_parameters() if p is None else np.asarray(p, dtype=float)
    lay = plant_state_layout(machine.n)
    x0 = np.array(model.init(p)[0]).ravel()
    z = ca.SX.sym("z", integrated_size(lay))
    rate = f.rates(z, ca.SX.zeros(machine.n - 1), ca.DM(p))[0]
    A = np.array(ca.Function("plant_rate_jacobian", [z], [ca.jacobian(rate, z)])(
        x0[: integrated_size(lay)]))
    values, vectors = np.linalg.eig(A)
    modes = []
    for lam, vec in zip(values, vectors.T, strict=True):
        omega = abs(lam)
        if lam.imag <= 0.0 or omega < 2 * np.pi * 0.01:
            continue
        joint = int(np.argmax(np.abs(vec[lay.slices["q"]]))) + 1
        modes.append(Mode(float(omega / (2 * np.pi)), float(-lam.real / omega), joint))
    return sorted(modes, key=lambda m: m.frequency_hz)
