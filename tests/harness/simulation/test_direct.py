"""The direct path: the paper's events, relief-bounded digging force, compiled = interpreted."""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np

from harness.scenario import load_scenario
from harness.simulation.direct import closed_loop, run_direct, run_plant
from models.mechanics.decomposition import decompose
from models.plant.hydraulics import actuators
from models.plant.model import plant_model, plant_state_layout
from models.seat_filter import seat_filter_model
from tests.helpers.conditioning_reference import causal_conditioned
from tests.helpers.kinematics import bucket_point_motion
from tests.helpers.machines import write_site_scenario

#: The paper's Table II (s): every event of the plant must match one of these to ±1 s.
PAPER_EVENTS = {"ground_contact": [(8.0, 9.0), (34.0, 35.0)], "dump": [(27.0, 28.0)]}


@cache
def _run(name: str):
    return run_plant(load_scenario(name))


def test_paper_cycle_events_fall_within_one_second_of_table_ii():
    """Start and end of each ground contact and dump, from the plant's own flags, within ±1 s
    of the paper's; no other events."""
    events = _run("paper_cycle").events
    for kind, expected in PAPER_EVENTS.items():
        found = events[events["kind"] == kind]
        assert len(found) == len(expected), events
        for (t0, t1), (_, row) in zip(expected, found.iterrows(), strict=True):
            assert abs(row["t_start"] - t0) <= 1.0, (kind, row)
            assert abs(row["t_end"] - t1) <= 1.0, (kind, row)


def test_paper_cycle_events_are_the_plant_state():
    """The events table is exactly the runs of the flag columns, and the flags are the tip's
    depth (below the ground line) and the payload's outflow (payload decreasing); the dig
    fills the bucket to at least 60 % of its capacity (measured 0.65)."""
    scenario = load_scenario("paper_cycle")
    s = _run("paper_cycle").signals
    np.testing.assert_array_equal(s["ground_contact"], s["true_depth"] > 0.0)
    payload_rate = np.gradient(s["true_payload"].to_numpy(), s["t"].to_numpy())
    dumping = s["dump"].to_numpy()
    assert dumping.any()
    assert (payload_rate[dumping] < 0).all()
    capacity = scenario.machine.bucket.capacity * scenario.soil.density
    assert s["true_payload"].max() >= 0.6 * capacity


def test_hard_digging_force_reaches_the_class_rating_and_the_relief_bounds_it():
    """In stiff clay the force on the bucket reaches the ~90 kN class (≥ 85 kN). The joint
    torques, recomputed independently by the payload-free decomposition from the truth
    (tau = T·1 − J^T F, models/README.md §3, F the reported force of soil and payload at the
    tip), equal the plant's applied torques less one couple on every joint: the payload's reaction
    m_p (g − a_p), which acts at its mass centre, not at the tip, with a_p by hand from the
    chain's kinematics. None exceeds its relief torque, and one comes within 10 % of it."""
    scenario = load_scenario("clay_hard_dig")
    machine = scenario.machine
    s = _run("clay_hard_dig").signals
    n = machine.n
    force = np.hypot(s["true_F_soil_x"], s["true_F_soil_y"])
    assert force.max() > 85e3
    cols = lambda prefix: s[[f"{prefix}{k}" for k in range(1, n + 1)]].to_numpy()  # noqa: E731
    q, dq, ddq = cols("true_q"), cols("true_dq"), cols("true_ddq")
    centre = np.array(machine.links[-1].c)  # the payload's default mass centre
    position, acceleration = bucket_point_motion(machine, q, dq, ddq, centre)
    tip, _ = bucket_point_motion(machine, q, dq, ddq, np.array(machine.links[-1].a))
    reaction = s["true_payload"].to_numpy()[:, None] * (
        np.array([0.0, -machine.gravity]) - acceleration)
    reported = s[["true_F_x", "true_F_y"]].to_numpy()
    np.testing.assert_allclose(reported - s[["true_F_soil_x", "true_F_soil_y"]].to_numpy(),
                               reaction, atol=1e-6 * np.abs(reaction).max())
    assert np.abs(reaction).max() > 1.5e3
    lever = position - tip
    couple = lever[:, 0] * reaction[:, 1] - lever[:, 1] * reaction[:, 0]
    d = decompose(machine, q, dq, ddq, reported)
    applied = cols("true_tau")
    scale = np.abs(applied).max(axis=0)
    np.testing.assert_allclose(d.tau - couple[:, None], applied, atol=1e-6 * scale.max())
    relief = np.array(actuators(machine).relief_torque)
    assert (np.abs(applied[:, 1:]).max(axis=0) < relief).all()
    assert (np.abs(applied[:, 1:]).max(axis=0) > 0.9 * relief).any()


def test_compiled_closed_loop_equals_casadi_evaluation():
    """The generated-C recurrence of the direct path and CasADi's own evaluation of the same
    step function agree to 1e-12 (1.3 s: a full chunk and a partial one)."""
    scenario = dataclasses.replace(load_scenario("bucket_impact"), duration=1.3)
    machine = scenario.machine
    loop = closed_loop(machine)
    assert loop.compiled
    model = plant_model(machine)
    p = model.parameter_vector(scenario.plant_overrides())
    x0, c = (np.asarray(v).ravel() for v in model.init(p))
    j = machine.n - 1
    steps = 260
    rng = np.random.default_rng(0)
    r = np.hstack([np.array(scenario.start_q) + 0.05 * rng.standard_normal((steps, j)),
                   0.1 * rng.standard_normal((steps, j))])
    q0 = x0[plant_state_layout(machine.n).slices["q"]][1:]
    xa0 = np.concatenate([x0, x0, q0, np.zeros(j)])
    p_twin = model.parameter_vector(scenario.plant_overrides() | {"soil_on": 0.0})
    d = np.concatenate([[2.0, 0.02, 0.01], actuators(machine).max_rate])
    x_end, y = loop(xa0, r, p, p_twin, c, d)
    x = xa0
    rows = []
    for k in range(steps):
        x, row = loop.step(x, r[k], p, p_twin, c, d)
        rows.append(np.asarray(row).ravel())
    np.testing.assert_allclose(y, np.array(rows), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(x_end, np.asarray(x).ravel(), rtol=1e-12, atol=1e-12)


def test_seat_estimate_on_paper_cycle_tracks_the_plant_s_true_seat_acceleration():
    """SalientSeat's w = 1 estimate (10 Hz conditioning) against the plant's own true_ddq1 where
    the tracks have pressed on the ground over their whole length for the last second (74 % of
    the record): there the seat unit's linear base is the plant's ground, so from the plant's
    truth it is the same physics (correlation ≥ 0.9995, measured 0.99989: the two models share
    only the link Lagrangians, and the force at the tip leaves out the payload's couple); from
    its sensors (noise, the force estimate's bias and lag, the pendulum inclinometer's
    acceleration) ≥ 0.83 (measured 0.847). Where an end of the tracks lifts (the dig's entry and
    exit, the rocking after it) the linear base does not hold, which is why those are left out."""
    scenario = load_scenario("paper_cycle")
    s = _run("paper_cycle").signals
    unit = seat_filter_model(scenario.machine)
    p = unit.parameter_vector({"cond_pass_hz": 10.0, "cond_stop_hz": 20.0})
    truth = causal_conditioned(s["true_ddq1"].to_numpy(), 10.0, 20.0)
    settled = np.ones(len(s), dtype=bool)
    settled[:400] = False
    for k in np.flatnonzero(s["true_track_contact"].to_numpy() < 1.0):
        settled[k : k + 200] = False
    assert 0.7 < settled.mean() < 0.8
    n = scenario.machine.n
    for prefix, force, rate, minimum in (("true_q", "true_F_", "true_dq1", 0.9995),
                                         ("q", "F_", "omega_seat", 0.83)):
        u = s[[f"{prefix}{k}" for k in range(1, n + 1)] + [f"{force}x", f"{force}y", rate]]
        y = unit.simulate(u.to_numpy(), p)
        alpha = y[:, [v.name for v in unit.outputs].index("alpha_total")]
        assert np.corrcoef(alpha[settled], truth[settled])[0, 1] >= minimum, prefix


def test_the_payload_never_exceeds_the_bucket_s_capacity():
    """A 0.05 m³ bucket in the paper's dig (which sweeps about 0.12 m³) fills to more than
    90 % of its 90 kg (ρ = 1800 kg/m³) and never beyond."""
    scenario = dataclasses.replace(load_scenario("paper_cycle"), duration=12.0)
    payload = run_plant(scenario, overrides={"bucket_capacity": 0.05}).signals["true_payload"]
    capacity = 0.05 * scenario.soil.density
    assert 0.9 * capacity < payload.max() <= capacity


def test_a_scenario_s_site_ground_is_the_plant_s_and_not_the_seat_s(tmp_path):
    """A scenario's ``[base]`` sets the ground under the tracks for the plant only: at rest
    the base's tilt under the machine's weight is ``θ = −τ_g / (k_b + G')``, inversely
    proportional to ``k_b`` but for gravity's own (destabilising) stiffness ``G'``, about 1 %
    of ``k_b`` here, so twice the stiffness gives 0.5 of the tilt within 1 %; the run is the
    plant's with ``k_b`` overridden, bit for bit; the seat unit still uses the machine
    file's ground."""
    paper = load_scenario("paper_cycle")
    machine = paper.machine
    stiff = 2.0 * machine.base.k_b
    site = dataclasses.replace(load_scenario(write_site_scenario(tmp_path, 2.0)), duration=1.0)
    on_file = dataclasses.replace(paper, duration=1.0)
    tilt_site = run_plant(site).signals["true_q1"].to_numpy()
    tilt_file = run_plant(on_file).signals["true_q1"].to_numpy()
    assert abs(tilt_site[0] / tilt_file[0] - 0.5) <= 0.005
    overridden = run_plant(on_file, overrides={"k_b": stiff, "c_b": 2.0 * machine.base.c_b}
                           ).signals
    np.testing.assert_array_equal(run_plant(site).signals.to_numpy(), overridden.to_numpy())
    seat = run_direct(site, {"coupled": 1})
    assert np.all(seat.signals["k_b_est"].to_numpy() == machine.base.k_b)
