"""The coupled path (``coupled = 1``): the bucket force through the compliant machine.

Checked against an independent calculation: the machine's mass matrix and tip Jacobian from the
textbook geometric Jacobians (not the unit's automatic differentiation of the link Lagrangians),
the linear machine ``M ẍ + C ẋ + K x = Jᵀ F`` simulated by ``scipy.signal.lsim``, fed the same
causal conditioning of the force.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from scipy import integrate, optimize, signal

from harness.simulation.direct import run_seat
from models.fmu.registry import unit_model
from models.machine import Machine, load_machine
from models.plant.hydraulics import actuators
from models.plant.tracks import track_moment, tracks
from models.seat.identification import KERN_SHARE_MAX, MIN_TILT_SWING, SETTLE_TIME
from models.seat.variables import STATUS_BEYOND_RANGE
from tests.helpers.conditioning_reference import causal_conditioned
from tests.helpers.kinematics import geometric_model
from tests.helpers.machines import scaled_machine_text

FS = 200.0
PASS_HZ, STOP_HZ = 10.0, 20.0
#: Relief torques out of reach: the range check has its own test.
NO_RELIEF = {f"tau_relief[{j}]": 1e12 for j in (2, 3, 4)}
#: The tracks' lift check out of reach: the relief test loads the boom with forces that also
#: lift the tracks' rear.
NO_LIFT = {"lift_share": 1e6}


def locked_attachment(machine: Machine) -> dict[str, float]:
    """Oil columns 10⁴ times as stiff and 10² times as damped as the machine's: the
    attachment moves as one body with the base."""
    hyd = actuators(machine)
    stiff = {f"k_h[{j}]": 1e4 * k for j, k in enumerate(hyd.stiffness, start=2)}
    return stiff | {f"c_h[{j}]": 1e2 * c for j, c in enumerate(hyd.damping, start=2)}


def simulate(u: np.ndarray, overrides: dict) -> dict[str, np.ndarray]:
    """The unit's outputs over the rows of ``u`` (compiled), by signal column name."""
    seat = run_seat(load_machine(), u, overrides)
    return {name: seat[name].to_numpy() for name in seat.columns}


def conditioned(x: np.ndarray) -> np.ndarray:
    """The unit's causal conditioning of a signal (or columns) at the module's corners."""
    return causal_conditioned(x, PASS_HZ, STOP_HZ, FS)


def force_record(seconds: float = 12.0) -> tuple[np.ndarray, np.ndarray]:
    """Two bursts of bucket force with a 3.7 Hz and a 7 Hz chatter, zero at both ends."""
    t = np.arange(round(seconds * FS)) / FS
    burst = np.sin(np.pi * np.clip((t - 1.0) / 3.0, 0, 1)) ** 2
    burst += 0.6 * np.sin(np.pi * np.clip((t - 6.0) / 2.0, 0, 1)) ** 2
    chatter = 1.0 + 0.3 * np.sin(2 * np.pi * 3.7 * t) + 0.15 * np.sin(2 * np.pi * 7.0 * t)
    return t, np.column_stack([-2.0e4 * burst * chatter, -1.2e4 * burst * chatter])


def test_coupled_path_is_the_linear_compliant_machine_driven_by_the_force():
    machine = load_machine()
    q0 = np.array(machine.base.q_nominal)
    t, F = force_record()
    u = np.column_stack([np.tile(q0, (t.size, 1)), F, np.zeros(t.size)])
    y = simulate(u, {"coupled": 1, "cond_pass_hz": PASS_HZ, "cond_stop_hz": STOP_HZ,
                     "stale_time": 0.0} | NO_RELIEF)

    M, J = geometric_model(machine, q0)
    hyd = actuators(machine)
    K = np.diag([machine.base.k_b, *hyd.stiffness])
    C = np.diag([machine.base.c_b, *hyd.damping])
    n = machine.n
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((n, 2)), Minv @ J.T])
    Cout = np.hstack([-Minv @ K, -Minv @ C])[:1]
    Dout = (Minv @ J.T)[:1]
    force = conditioned(F)
    _, exact, _ = signal.lsim((A, B, Cout, Dout), force, t)
    trapezoidal = signal.dlti(*signal.cont2discrete((A, B, Cout, Dout), 1 / FS, "bilinear")[:4],
                              dt=1 / FS)
    _, discrete, _ = signal.dlsim(trapezoidal, force)

    got = y["alpha_sel"]
    scale = np.max(np.abs(exact))
    assert scale > 0.1  # a real response, well above round-off
    # the unit's trapezoidal rule is the bilinear transform of this machine: equal to round-off
    np.testing.assert_allclose(got, discrete.ravel(), atol=1e-12 * scale)
    # and close to the continuous machine: the rule warps the 24 Hz bucket mode (ωh = 0.76)
    assert np.max(np.abs(got - exact)) <= 2e-2 * scale
    assert np.corrcoef(got, exact)[0, 1] >= 0.9997
    assert not np.any(y["status"].astype(int) & STATUS_BEYOND_RANGE)


def test_rigid_attachment_limit_is_the_base_transfer():
    """Oil columns 10⁴ times stiffer (damping 10² times, the same damping ratio): the attachment
    is rigid and the coupled path is the study's H[−tau_ex1] with the whole machine's M_11 (the
    same unit with coupled = 0)."""
    machine = load_machine()
    q0 = np.array(machine.base.q_nominal)
    t, F = force_record(8.0)
    u = np.column_stack([np.tile(q0, (t.size, 1)), F, np.zeros(t.size)])
    stiff = locked_attachment(machine)
    base = {"cond_pass_hz": PASS_HZ, "cond_stop_hz": STOP_HZ, "stale_time": 0.0} | NO_RELIEF
    coupled = simulate(u, base | stiff | {"coupled": 1})["alpha_sel"]
    rigid = simulate(u, base)["alpha_sel"]
    scale = np.max(np.abs(rigid))
    assert np.max(np.abs(coupled - rigid)) <= 1.5e-3 * scale
    # and with the machine's own columns the two differ: the compliance matters
    compliant = simulate(u, base | {"coupled": 1})["alpha_sel"]
    assert np.max(np.abs(compliant - rigid)) >= 0.3 * scale


def test_other_sources_still_go_through_the_base_transfer():
    """Superposition: coupled with w_ext and w_acc[2] = the coupled bucket force + the rigid
    transfer of the boom's acceleration term."""
    rng = np.random.default_rng(3)
    machine = load_machine()
    t, F = force_record(6.0)
    q = np.tile(machine.base.q_nominal, (t.size, 1))
    q[:, 1] += 0.1 * np.sin(2 * np.pi * 0.4 * t) + 1e-3 * np.cumsum(rng.normal(size=t.size)) / 50
    u = np.column_stack([q, F, np.zeros(t.size)])
    base = {"cond_pass_hz": PASS_HZ, "cond_stop_hz": STOP_HZ, "stale_time": 0.0} | NO_RELIEF
    both = simulate(u, base | {"coupled": 1, "w_acc[2]": 1.0})["alpha_sel"]
    parts = (simulate(u, base | {"coupled": 1})["alpha_sel"]
             + simulate(u, base | {"w_ext": 0.0, "w_acc[2]": 1.0})["alpha_sel"])
    np.testing.assert_allclose(both, parts, atol=1e-9 * np.max(np.abs(both)))


def test_beyond_relief_the_coupled_path_fades_to_the_measured_seat_acceleration():
    """A boom loaded past its relief valve: the coupled path gives way to ``w_ext·alpha_imu``
    at once, status says so, and it comes back linearly over ``beyond_release``."""
    machine = load_machine()
    q0 = np.array(machine.base.q_nominal)
    t = np.arange(round(10.0 * FS)) / FS
    # F_y = −80 kN puts the boom at 1.13 of its relief torque, −20 kN at 0.40
    load = np.interp(t, [0.0, 1.0, 2.0, 5.0, 5.5, 10.0], [-2e4, -2e4, -8e4, -8e4, -2e4, -2e4])
    F = np.column_stack([np.zeros_like(t), load * (1.0 + 0.05 * np.sin(2 * np.pi * 2.0 * t))])
    omega = 0.01 * np.sin(2 * np.pi * 1.3 * t)
    u = np.column_stack([np.tile(q0, (t.size, 1)), F, omega])
    base = {"coupled": 1, "w_ext": 0.8, "cond_pass_hz": PASS_HZ, "cond_stop_hz": STOP_HZ,
            "stale_time": 0.0} | NO_LIFT
    y = simulate(u, base)
    model = simulate(u, base | NO_RELIEF)["alpha_sel"]
    imu = 0.8 * y["alpha_imu"]
    sel = y["alpha_sel"]
    share = np.abs(y["tau2"]) / actuators(machine).relief_torque[0]
    beyond = (y["status"].astype(int) & STATUS_BEYOND_RANGE) > 0
    np.testing.assert_array_equal(beyond, share > 0.85)
    full = share >= 0.95
    assert full.sum() > 400
    np.testing.assert_allclose(sel[full], imu[full], atol=1e-12)
    # as the load falls, the weight on the IMU path falls by h per second (beyond_release 1 s)
    # but never below the share's own target
    last_full = int(np.nonzero(full)[0][-1])
    target = np.clip((share - 0.85) / 0.1, 0.0, 1.0)
    for k in (last_full + 40, last_full + 100, last_full + 160):
        weight = (sel[k] - model[k]) / (imu[k] - model[k])
        assert weight == pytest.approx(max(target[k], 1.0 - (k - last_full) / FS), abs=1e-9)
    np.testing.assert_allclose(sel[last_full + 200 :], model[last_full + 200 :], atol=1e-12)


def rigid_base_run(machine: Machine, t: np.ndarray, F: np.ndarray) -> dict[str, np.ndarray]:
    """The machine with its attachment locked at ``q_nominal``, pitching on the tracks'
    one-sided ground (the plant's law, :func:`models.plant.tracks.track_moment`) under the
    bucket force ``F``: ``M_11 q̈_1 = M_ground − G_1(q_1) − tau_ex1(q_1, F)``, with ``M_11``
    and the tip from the geometric model and the gravity moment from the mass centres turned
    by ``q_1``, integrated by scipy's ``solve_ivp`` from rest."""
    contact = tracks(machine)
    m_lin, load_s = ca.SX.sym("m"), ca.SX.sym("N")
    law = ca.Function("law", [m_lin, load_s],
                      [track_moment(m_lin, load_s, contact.length, contact.centre)[0]])
    weight = machine.gravity * machine.m.sum()
    level = np.r_[0.0, machine.base.q_nominal[1:]]
    M, J = geometric_model(machine, level)
    inertia = M[0, 0]  # the locked machine pitches as one body about the pivot
    tip_level = np.array([J[1, 0], -J[0, 0]])  # ∂p/∂q_1 = ẑ × p, so p = (J_y, −J_x)
    centre_level = np.zeros(2)  # Σ m_i p_ci
    phi, joint = np.cumsum(level), np.zeros(2)
    for i in range(machine.n):
        rot = np.array([[np.cos(phi[i]), -np.sin(phi[i])], [np.sin(phi[i]), np.cos(phi[i])]])
        centre_level += machine.m[i] * (joint + rot @ machine.c[i])
        joint = joint + rot @ machine.a[i]

    def turned(v: np.ndarray, angle: float) -> np.ndarray:
        return np.array([np.cos(angle) * v[0] - np.sin(angle) * v[1],
                         np.sin(angle) * v[0] + np.cos(angle) * v[1]])

    def gravity_moment(q1: float) -> float:
        return machine.gravity * turned(centre_level, q1)[0]

    def acceleration(tt: float, x: np.ndarray) -> float:
        f = np.array([np.interp(tt, t, F[:, 0]), np.interp(tt, t, F[:, 1])])
        tip = turned(tip_level, x[0])
        tau_ex = -(tip[0] * f[1] - tip[1] * f[0])
        linear = -machine.base.k_b * (x[0] - machine.base.q1_rest) - machine.base.c_b * x[1]
        ground = float(law(linear, weight - f[1]))
        return (ground - gravity_moment(x[0]) - tau_ex) / inertia

    at_rest = optimize.brentq(lambda q: float(law(-machine.base.k_b * q, weight))
                              - gravity_moment(q), -0.05, 0.05, xtol=1e-15)
    solution = integrate.solve_ivp(lambda tt, x: [x[1], acceleration(tt, x)], (t[0], t[-1]),
                                   [at_rest, 0.0], t_eval=t, rtol=1e-10, atol=1e-12,
                                   max_step=0.002)
    ddq1 = np.array([acceleration(tt, x) for tt, x in zip(t, solution.y.T, strict=True)])
    return {"q1": solution.y[0], "dq1": solution.y[1], "ddq1": ddq1}


#: The unit on :func:`rigid_base_run`: coupled, its inputs clean and never stale, the
#: inclinometer reading the tilt alone (the reference's q1), relief out of reach.
RIGID_BASE = {"coupled": 1, "cond_pass_hz": PASS_HZ, "cond_stop_hz": STOP_HZ, "stale_time": 0.0,
              "inclinometer[1]": 0.0, "inclinometer[2]": 0.0} | NO_RELIEF


def rigid_base_inputs(machine: Machine, run: dict[str, np.ndarray], F: np.ndarray) -> np.ndarray:
    """The seat unit's inputs of a :func:`rigid_base_run`: the attachment at ``q_nominal``, the
    base's pitch and rate, the bucket force."""
    q = np.tile(machine.base.q_nominal, (F.shape[0], 1))
    q[:, 0] = run["q1"]
    return np.column_stack([q, F, run["dq1"]])


def linear_kern_share(machine: Machine, run: dict[str, np.ndarray], F: np.ndarray) -> np.ndarray:
    """The linear law's moment in a :func:`rigid_base_run` on ``machine``'s ground as a share
    of the tracks' kern (above 1 an edge lifts)."""
    contact = tracks(machine)
    load = machine.gravity * machine.m.sum() - F[:, 1]
    base = machine.base
    linear = -base.k_b * (run["q1"] - base.q1_rest) - base.c_b * run["dq1"]
    return np.abs(linear - load * contact.centre) / (load * contact.length / 6.0)


def test_a_force_that_lifts_the_tracks_acts_through_the_one_sided_ground():
    """A bucket force that lifts the tracks' rear edge (the kern's share up to 2.0, the contact
    down to 70 % of the length) on the machine with its attachment locked: the coupled path is
    the machine's own acceleration under that force on the one-sided ground (its twin without
    the force stands still), to within 2.5 % of its peak (measured 1.8 %); the linear spring
    alone is 41 % off. With the lift check on (the default), status reports the handover to
    the measured acceleration while, and only while, the force lifts the tracks."""
    machine = load_machine()
    stiff = locked_attachment(machine)
    t, F = force_record(8.0)
    F = np.column_stack([np.zeros_like(t), -1.6 * F[:, 1]])  # the bucket pulled up: 19 kN
    run = rigid_base_run(machine, t, F)
    u = rigid_base_inputs(machine, run, F)
    settings = RIGID_BASE | stiff
    got = simulate(u, settings | NO_LIFT)["alpha_sel"]
    expected = conditioned(run["ddq1"][:, None])[:, 0]
    scale = np.max(np.abs(expected))
    assert scale > 0.3
    assert np.max(np.abs(got - expected)) <= 0.025 * scale
    linear = rigid_base_run(dataclasses.replace(machine, base=dataclasses.replace(
        machine.base, track_length=100.0)), t, F)
    assert np.max(np.abs(conditioned(linear["ddq1"][:, None])[:, 0] - expected)) \
        >= 0.35 * scale

    lifted = linear_kern_share(machine, run, F) > 1.0
    status = simulate(u, settings)["status"].astype(int)
    beyond = np.nonzero(status & STATUS_BEYOND_RANGE)[0]
    latency = round(0.1 * FS)  # the conditioning's (0.091 s at 10:20 Hz), on the sample grid
    assert beyond.size > 0.5 * lifted.sum()
    spell = np.nonzero(lifted)[0]
    assert beyond[0] >= spell[0] and beyond[-1] <= spell[-1] + latency


def test_identification_learns_from_a_lifted_edge_only_while_it_starts():
    """The machine with its attachment locked on a ground twice as stiff and as damped as its
    file's, its bucket pulled up by 19 kN (in 0.1 s) and a 1.2 kN sway at 1.7 Hz: the base
    rocks across the tracks' kern from the start, and from 2 s on the rear edge stays lifted
    (the linear law's moment 1.01–1.21 of the kern) while the base rocks by more than the
    excitation the unit asks for. Told the file's ground, the unit learns while it starts
    (``k_b`` from 0.5 to 0.81 of the site's by 2 s; learning on full contact alone it learns
    nothing here, the edge lifting in every cycle) and then holds the estimate bit for bit,
    though the base keeps rocking on the lifted edge: after the start only full contact counts.
    (Measured with the start held open for the whole run: the estimate keeps learning from the
    lifted spell, through the inverse law, to ``k_b`` 0.19 % and ``c_b`` 4.6 % off at the
    end.)"""
    machine = load_machine()
    site = dataclasses.replace(machine, base=dataclasses.replace(
        machine.base, k_b=2.0 * machine.base.k_b, c_b=2.0 * machine.base.c_b))
    stiff = locked_attachment(machine)
    t = np.arange(0.0, 12.0, 1.0 / FS)
    ramp = np.clip(t / 0.1, 0.0, 1.0)
    F = np.column_stack([np.zeros_like(t),
                         -ramp * (19e3 + 1.2e3 * np.sin(2.0 * np.pi * 1.7 * t))])
    run = rigid_base_run(site, t, F)
    share = linear_kern_share(site, run, F)
    later = t >= 2.0
    assert share[later].min() >= 1.0
    # the sway's tilt alone (a sinusoid of standard deviation MIN_TILT_SWING spans 2√2 of it)
    # is beyond the excitation the unit asks for (measured 4.3e-4 rad peak to peak)
    assert np.ptp(run["q1"][later]) >= 2.0 * np.sqrt(2.0) * MIN_TILT_SWING
    u = rigid_base_inputs(machine, run, F)
    settings = RIGID_BASE | stiff | {"base_identify": 1}
    out = simulate(u, settings)
    k_est, c_est = out["k_b_est"], out["c_b_est"]
    assert k_est[0] == pytest.approx(0.5 * site.base.k_b)
    assert k_est[later][0] >= 0.75 * site.base.k_b
    assert np.all(k_est[later] == k_est[later][0])
    assert np.all(c_est[later] == c_est[later][0])


def test_shipped_coupled_designs_are_the_bucket_force_through_the_machine():
    from harness.designs import load_designs

    designs = load_designs(unit_model("SalientSeat", load_machine()))
    for name in ("selective_coupled", "selective_coupled_soft", "selective_coupled_adaptive",
                 "selective_coupled_ground", "selective_coupled_adaptive_ground",
                 "selective_coupled_split", "selective_coupled_split_ground"):
        settings = designs[name].parameters
        weights = {k: v for k, v in settings.items() if k.startswith("w_")}
        assert settings["coupled"] == 1 and settings["source_mode"] == 0
        assert weights == {"w_ext": 1.0}
    assert designs["selective_coupled_ground"].parameters["base_identify"] == 1
    assert designs["selective_coupled_adaptive_ground"].parameters["base_identify"] == 1
    assert designs["selective_coupled_soft"].parameters["post_lowpass_hz"] == 4.0
    assert designs["selective_coupled_adaptive"].parameters["F_noise_measured"] == 1
    # the split designs: each force component's own low-pass, opened by the measured noise,
    # and none after the model; the one identifying the ground differs from it only so
    split = designs["selective_coupled_split"].parameters
    assert (split["F_lowpass_x_hz"], split["F_lowpass_y_hz"]) == (1.5, 3.5)
    assert split["F_noise_measured"] == 1 and "post_lowpass_hz" not in split
    assert designs["selective_coupled_split_ground"].parameters == split | {"base_identify": 1}


def test_identification_learns_again_a_settling_time_after_the_spring_and_after_bad_input():
    """The locked machine on twice its file's ground, rocked by a 3 kN sway at 1.7 Hz. A bucket
    pulled up by 19 kN from 3 s to 5 s lifts the tracks' edge (the linear law's moment up to
    2 of the kern): the unit sees the ground's moment through its conditioning, a latency ``L``
    late, and learns again ``SETTLE_TIME`` after that, ``L + SETTLE_TIME`` after the last
    sample off the spring (measured 0.39 s). The same sway with the IMU's rate NaN from 3 s to
    5 s instead: the estimate learns nothing during the spell and again ``SETTLE_TIME`` after
    it, to the sample (measured 0.300 s). (Waiting one latency after a spell off the spring
    instead was measured and not kept, models/README.md §4.3.)"""
    machine = load_machine()
    site = dataclasses.replace(machine, base=dataclasses.replace(
        machine.base, k_b=2.0 * machine.base.k_b, c_b=2.0 * machine.base.c_b))
    settings = RIGID_BASE | locked_attachment(machine) | {"base_identify": 1}
    t = np.arange(0.0, 10.0, 1.0 / FS)
    sway = 3e3 * np.sin(2.0 * np.pi * 1.7 * t) * np.clip(t / 0.5, 0.0, 1.0)
    pulled = np.clip((t - 3.0) / 0.1, 0.0, 1.0) * np.clip((5.0 - t) / 0.1, 0.0, 1.0)

    def learning_after(F: np.ndarray, spoiled: np.ndarray | None = None):
        run = rigid_base_run(site, t, F)
        u = rigid_base_inputs(machine, run, F)
        if spoiled is not None:
            u[spoiled, 6] = np.nan
        out = simulate(u, settings)
        learnt = np.flatnonzero(np.diff(out["k_b_est"]) != 0.0) + 1
        return run, out["latency"][-1], learnt

    F = np.column_stack([np.zeros_like(t), -(19e3 * pulled + sway)])
    run, latency, learnt = learning_after(F)
    off = np.flatnonzero(linear_kern_share(site, run, F) > KERN_SHARE_MAX)
    assert t[off].min() < 3.5 and t[off].max() > 4.8
    first = learnt[learnt > off[-1]][0]
    assert t[first] - t[off[-1]] == pytest.approx(latency + SETTLE_TIME, abs=0.02)

    sway_only = np.column_stack([np.zeros_like(t), -sway])
    bad = (t >= 3.0) & (t < 5.0)
    _, _, learnt = learning_after(sway_only, bad)
    spell = np.flatnonzero(bad)
    assert not np.any((learnt >= spell[0]) & (learnt <= spell[-1]))
    first = learnt[learnt > spell[-1]][0]
    assert t[first] - t[spell[-1]] == pytest.approx(SETTLE_TIME, abs=1.0 / FS)


@pytest.mark.parametrize("mass", [0.25, 4.0])
def test_identification_weighs_its_prior_alike_on_a_machine_of_any_mass(tmp_path, mass):
    """The locked machine on twice its file's ground, rocked by a 3 kN sway at 1.7 Hz, and the
    same machine with every mass, inertia, stiffness and damping ``mass`` times as large (its
    file written by the scaling of the outside machines), rocked by ``mass`` times the force:
    the same motion (its equation is homogeneous in them). So the base's equation is the same
    in relative units, and so must the relative estimate be, prior included: ``k_b_est`` and
    ``c_b_est`` over their file's values agree along the run to 1e-6 on both machines (with a
    fixed torque unit the prior weighed 16 times more on the machine a quarter as heavy and 16
    times less on the one four times as heavy: up to 36 % apart here), and both end within 2 %
    of the site's stiffness and 10 % of its damping."""
    machine = load_machine()
    scaled_file = tmp_path / "scaled.toml"
    scaled_file.write_text(scaled_machine_text(1.0, mass))
    scaled = load_machine(scaled_file)
    t = np.arange(0.0, 10.0, 1.0 / FS)
    sway = 3e3 * np.sin(2.0 * np.pi * 1.7 * t) * np.clip(t / 0.5, 0.0, 1.0)
    F = np.column_stack([np.zeros_like(t), -sway])

    def relative_estimates(on: Machine, force: np.ndarray):
        site = dataclasses.replace(on, base=dataclasses.replace(
            on.base, k_b=2.0 * on.base.k_b, c_b=2.0 * on.base.c_b))
        run = rigid_base_run(site, t, force)
        settings = RIGID_BASE | locked_attachment(on) | {"base_identify": 1}
        seat = run_seat(on, rigid_base_inputs(on, run, force), settings)
        return (run["q1"], seat["k_b_est"].to_numpy() / site.base.k_b,
                seat["c_b_est"].to_numpy() / site.base.c_b)

    q1, k_rel, c_rel = relative_estimates(machine, F)
    q1_scaled, k_scaled, c_scaled = relative_estimates(scaled, mass * F)
    np.testing.assert_allclose(q1_scaled, q1, rtol=0.0, atol=1e-9)
    assert np.count_nonzero(np.diff(k_rel)) > 100
    np.testing.assert_allclose(k_scaled, k_rel, rtol=1e-6)
    np.testing.assert_allclose(c_scaled, c_rel, rtol=1e-6)
    assert abs(k_rel[-1] - 1.0) <= 0.02 and abs(c_rel[-1] - 1.0) <= 0.1
