"""The decomposition against hand-derived equations, a Newton–Euler recursion, and its own
algebraic properties (closure, triangularity, homogeneity, linearity)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.machine import Base, Link, Machine, Seat, load_machine
from models.mechanics.decomposition import decompose, decomposition_function

#: Values of an independent rigid-body library (tests/data/README.md): 24 states of the shipped
#: machine with their joint torques, external terms and partial torques.
REFERENCE = Path(__file__).resolve().parents[2] / "data" / "decomposition_sk135sr5.csv"


def machine_of(links: list[tuple], gravity: float = 9.81) -> Machine:
    """A machine from (a, c, m, I) tuples."""
    n = len(links)
    return Machine(
        name="test",
        gravity=gravity,
        links=tuple(
            Link(f"l{i}", tuple(a), tuple(c), m, inertia, -3.0, 3.0)
            for i, (a, c, m, inertia) in enumerate(links)
        ),
        base=Base(k_b=1e6, c_b=1e4, q1_rest=0.0, q_nominal=tuple([0.0] * n)),
        seat=Seat(point=(0.0, 1.0)),
    )


def evaluate(machine: Machine, q, dq, ddq, F=(0.0, 0.0)):
    out = decomposition_function(machine.n)(q, dq, ddq, F, machine.chain_parameters())
    n = machine.n
    arr = [np.asarray(o.full()).ravel() for o in out]
    return {
        "tau": arr[0],
        "tau_ex": arr[1],
        "T": arr[2].reshape(n, n),
        "G": arr[3].reshape(n, n),
        "P": arr[4].reshape(3, n, n, n),
        "P0res": arr[5].reshape(n, n),
        "M": arr[6].reshape(n, n),
        "sources": arr[7],
    }


# ---------------------------------------------------------------- hand-derived equations


def test_one_link_matches_hand_derivation():
    a, c, m, inertia, g = (1.3, 0.2), (0.6, -0.15), 7.0, 0.9, 9.81
    machine = machine_of([(a, c, m, inertia)], g)
    q, dq, ddq, F = 0.7, -1.1, 2.3, (30.0, -45.0)
    out = evaluate(machine, [q], [dq], [ddq], F)
    # L = ½(I + m|c|²)qdot² − m g (c_x sin q + c_y cos q)
    inertia_pivot = inertia + m * (c[0] ** 2 + c[1] ** 2)
    gravity = m * g * (c[0] * np.cos(q) - c[1] * np.sin(q))
    # tip = R(q) a; J = dtip/dq; tau_ex = −Jᵀ F
    J = np.array([-a[0] * np.sin(q) - a[1] * np.cos(q), a[0] * np.cos(q) - a[1] * np.sin(q)])
    tau_ex = -J @ np.array(F)
    assert out["T"][0, 0] == pytest.approx(inertia_pivot * ddq + gravity, rel=1e-13)
    assert out["tau_ex"][0] == pytest.approx(tau_ex, rel=1e-13)
    assert out["tau"][0] == pytest.approx(inertia_pivot * ddq + gravity + tau_ex, rel=1e-13)
    # the paper's linearised static term and its residual
    dG = m * g * (-c[0] * np.sin(q) - c[1] * np.cos(q))
    assert out["P"][0, 0, 0, 0] == pytest.approx(dG * q, rel=1e-13)
    assert out["P0res"][0, 0] == pytest.approx(gravity - dG * q, rel=1e-12)
    # no velocity term for a single link
    assert out["P"][1, 0, 0, 0] == pytest.approx(0.0, abs=1e-12)


def test_two_link_matches_textbook_equations():
    l1, lc1, lc2, m1, m2, I1, I2, g = 2.0, 0.8, 0.7, 5.0, 3.0, 0.4, 0.25, 9.81
    machine = machine_of([((l1, 0.0), (lc1, 0.0), m1, I1), ((1.5, 0.0), (lc2, 0.0), m2, I2)], g)
    q = np.array([0.4, -0.9])
    dq = np.array([0.8, -1.7])
    ddq = np.array([-0.6, 2.1])
    out = evaluate(machine, q, dq, ddq)
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M11 = I1 + m1 * lc1**2 + I2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2)
    M12 = I2 + m2 * (lc2**2 + l1 * lc2 * c2)
    M22 = I2 + m2 * lc2**2
    h = -m2 * l1 * lc2 * s2
    g1 = g * ((m1 * lc1 + m2 * l1) * np.cos(q[0]) + m2 * lc2 * np.cos(q[0] + q[1]))
    g2 = g * m2 * lc2 * np.cos(q[0] + q[1])
    tau1 = M11 * ddq[0] + M12 * ddq[1] + h * (2 * dq[0] * dq[1] + dq[1] ** 2) + g1
    tau2 = M12 * ddq[0] + M22 * ddq[1] - h * dq[0] ** 2 + g2
    np.testing.assert_allclose(out["tau"], [tau1, tau2], rtol=1e-13)
    np.testing.assert_allclose(out["M"], [[M11, M12], [M12, M22]], rtol=1e-13)
    # partial torques: link 1 alone, and link 2's share
    T11 = (I1 + m1 * lc1**2) * ddq[0] + m1 * g * lc1 * np.cos(q[0])
    np.testing.assert_allclose(out["T"], [[T11, tau1 - T11], [0.0, tau2]], rtol=1e-12,
                               atol=1e-12)
    # link 2's velocity term at joint 1 is h(2 q1' q2' + q2'²); its ½-split over sources
    vel = out["P"][1, 0, 1, :]
    assert vel.sum() == pytest.approx(h * (2 * dq[0] * dq[1] + dq[1] ** 2), rel=1e-12)
    assert vel[0] == pytest.approx(h * dq[0] * dq[1], rel=1e-12)
    assert vel[1] == pytest.approx(h * (dq[0] * dq[1] + dq[1] ** 2), rel=1e-12)


# ---------------------------------------------------------------- an independent recursion


def newton_euler(machine: Machine, q, dq, ddq, F) -> np.ndarray:
    """Planar recursive Newton–Euler, written independently of the Lagrangian code."""
    n = machine.n
    phi, omega, alpha = np.cumsum(q), np.cumsum(dq), np.cumsum(ddq)

    def rot(x):
        return np.array([[np.cos(x), -np.sin(x)], [np.sin(x), np.cos(x)]])

    def perp(v):
        return np.array([-v[1], v[0]])

    def cross(r, f):
        return r[0] * f[1] - r[1] * f[0]

    joints, acc_joint = [np.zeros(2)], [np.zeros(2)]
    com, acc_com = [], []
    for i in range(n):
        r_a = rot(phi[i]) @ machine.a[i]
        r_c = rot(phi[i]) @ machine.c[i]
        com.append(joints[i] + r_c)
        acc_com.append(acc_joint[i] + alpha[i] * perp(r_c) - omega[i] ** 2 * r_c)
        joints.append(joints[i] + r_a)
        acc_joint.append(acc_joint[i] + alpha[i] * perp(r_a) - omega[i] ** 2 * r_a)
    g = np.array([0.0, machine.gravity])
    force_next = -np.asarray(F, dtype=float)  # the tip pushes on the soil with −F
    moment_next = 0.0
    tau = np.zeros(n)
    for i in reversed(range(n)):
        inertial = machine.m[i] * (acc_com[i] + g)
        force = inertial + force_next
        moment = (
            machine.I[i] * alpha[i]
            + cross(com[i] - joints[i], inertial)
            + cross(joints[i + 1] - joints[i], force_next)
            + moment_next
        )
        tau[i] = moment
        force_next, moment_next = force, moment
    return tau


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.floats(-2.5, 2.5), min_size=12, max_size=12),
    st.tuples(st.floats(-1e5, 1e5), st.floats(-1e5, 1e5)),
)
def test_four_links_equal_newton_euler(state, force):
    machine = load_machine()
    q, dq, ddq = np.split(np.array(state), 3)
    tau = evaluate(machine, q, dq, ddq, force)["tau"]
    expected = newton_euler(machine, q, dq, ddq, force)
    scale = np.max(np.abs(expected)) + 1.0
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-10 * scale)


def test_reference_values_from_an_independent_library():
    ref = pd.read_csv(REFERENCE)
    machine = load_machine()
    n = machine.n
    cols = lambda p: [f"{p}{k}" for k in range(1, n + 1)]  # noqa: E731
    d = decompose(machine, ref[cols("q")], ref[cols("dq")], ref[cols("ddq")], ref[["F_x", "F_y"]])
    tau_ref = ref[cols("tau")].to_numpy()
    np.testing.assert_allclose(d.tau, tau_ref, rtol=1e-8, atol=1e-8 * np.abs(tau_ref).max())
    np.testing.assert_allclose(d.tau_ex, ref[cols("tau_ex")], rtol=1e-8, atol=1e-6)
    for k in range(1, n + 1):
        for i in range(1, n + 1):
            expected = ref[f"T_{k}_{i}"].to_numpy()
            np.testing.assert_allclose(
                d.T[:, k - 1, i - 1], expected, rtol=1e-8, atol=1e-8 * np.abs(tau_ref).max()
            )


# ---------------------------------------------------------------- algebraic properties


@st.composite
def random_machine_and_state(draw):
    n = draw(st.integers(1, 5))
    links = []
    for _ in range(n):
        a = (draw(st.floats(-3, 3)), draw(st.floats(-3, 3)))
        c = (draw(st.floats(-2, 2)), draw(st.floats(-2, 2)))
        links.append((a, c, draw(st.floats(0.1, 2e4)), draw(st.floats(0.01, 2e4))))
    machine = machine_of(links, draw(st.floats(1.0, 12.0)))
    vec = st.lists(st.floats(-3, 3), min_size=n, max_size=n)
    q, dq, ddq = (np.array(draw(vec)) for _ in range(3))
    F = np.array([draw(st.floats(-1e5, 1e5)), draw(st.floats(-1e5, 1e5))])
    return machine, q, dq, ddq, F


def _scale(out) -> float:
    return 1.0 + np.max(np.abs(out["T"])) + np.max(np.abs(out["tau"]))


@settings(max_examples=60, deadline=None)
@given(random_machine_and_state())
def test_closure_of_components_and_of_torques(case):
    machine, q, dq, ddq, F = case
    out = evaluate(machine, q, dq, ddq, F)
    tol = 1e-12 * _scale(out)
    P = out["P"]
    np.testing.assert_allclose(P[2].sum(-1) + P[1].sum(-1) + out["G"], out["T"], atol=tol, rtol=0)
    np.testing.assert_allclose(out["T"].sum(1) + out["tau_ex"], out["tau"], atol=tol, rtol=0)
    np.testing.assert_allclose(P[0].sum(-1) + out["P0res"], out["G"], atol=tol, rtol=0)
    # joint 1's sources add up to the driving torque d = tau_1 − M_11 qddot_1
    d = out["tau"][0] - out["M"][0, 0] * ddq[0]
    assert out["sources"].sum() == pytest.approx(d, abs=tol * (1 + abs(ddq[0])))


@settings(max_examples=40, deadline=None)
@given(random_machine_and_state())
def test_upper_triangular_and_causal_sources(case):
    machine, q, dq, ddq, F = case
    out = evaluate(machine, q, dq, ddq, F)
    n = machine.n
    tol = 1e-12 * _scale(out)
    for k in range(n):
        for i in range(k):
            assert abs(out["T"][k, i]) <= tol
    # link i's Lagrangian holds no joint beyond i: no component from a source s > i
    for i in range(n):
        for s in range(i + 1, n):
            assert np.all(np.abs(out["P"][:, :, i, s]) <= tol)


@settings(max_examples=40, deadline=None)
@given(random_machine_and_state(), st.floats(-4.0, 4.0))
def test_velocity_terms_quadratic_and_acceleration_terms_linear(case, lam):
    machine, q, dq, ddq, _ = case
    n = machine.n
    zero = np.zeros(n)
    G = evaluate(machine, q, zero, zero)["T"]
    V = evaluate(machine, q, dq, zero)["T"] - G
    V_scaled = evaluate(machine, q, lam * dq, zero)["T"] - G
    tol = 1e-11 * (1.0 + np.max(np.abs(V)) * (1 + lam**2) + np.max(np.abs(G)))
    np.testing.assert_allclose(V_scaled, lam**2 * V, atol=tol, rtol=0)
    A = evaluate(machine, q, zero, ddq)["T"] - G
    A_scaled = evaluate(machine, q, zero, lam * ddq)["T"] - G
    other = evaluate(machine, q, zero, dq)["T"] - G
    both = evaluate(machine, q, zero, ddq + dq)["T"] - G
    tol = 1e-11 * (1.0 + np.max(np.abs(A)) * (1 + abs(lam)) + np.max(np.abs(G)))
    np.testing.assert_allclose(A_scaled, lam * A, atol=tol, rtol=0)
    np.testing.assert_allclose(both, A + other, atol=tol + 1e-11 * np.max(np.abs(other)), rtol=0)


@settings(max_examples=40, deadline=None)
@given(random_machine_and_state())
def test_tau_ex1_is_minus_the_moment_of_F_about_the_pivot(case):
    machine, q, dq, ddq, F = case
    out = evaluate(machine, q, dq, ddq, F)
    phi = np.cumsum(q)
    tip = sum(
        np.array([[np.cos(p), -np.sin(p)], [np.sin(p), np.cos(p)]]) @ machine.a[i]
        for i, p in enumerate(phi)
    )
    moment = tip[0] * F[1] - tip[1] * F[0]
    assert out["tau_ex"][0] == pytest.approx(-moment, abs=1e-9 * (1 + abs(moment)))


def test_default_machine_check_values_of_spec():
    machine = load_machine()
    q = np.deg2rad([0.0, 40.0, -100.0, -60.0])
    out = evaluate(machine, q, np.zeros(4), np.zeros(4))
    assert out["M"][0, 0] == pytest.approx(7.87e4, rel=5e-3)
    # tip by a unit force: tau_ex = −Jᵀ F, and J's first column is (−y, x) of the tip
    fx = evaluate(machine, q, np.zeros(4), np.zeros(4), (1.0, 0.0))["tau_ex"][0]
    fy = evaluate(machine, q, np.zeros(4), np.zeros(4), (0.0, 1.0))["tau_ex"][0]
    tip = np.array([-fy, fx])
    np.testing.assert_allclose(tip, [4.61, 1.60], atol=0.01)


def test_base_compliance_gives_the_documented_pitch_mode():
    machine = load_machine()
    M11 = evaluate(machine, np.array(machine.base.q_nominal), np.zeros(4), np.zeros(4))["M"][0, 0]
    f = np.sqrt(machine.base.k_b / M11) / (2 * np.pi)
    zeta = machine.base.c_b / (2 * np.sqrt(machine.base.k_b * M11))
    assert f == pytest.approx(2.5, rel=2e-3)
    assert zeta == pytest.approx(0.15, rel=5e-3)


def test_batch_equals_single_evaluations():
    machine = load_machine()
    rng = np.random.default_rng(3)
    q, dq, ddq = (rng.normal(size=(300, 4)) for _ in range(3))
    F = rng.normal(scale=1e4, size=(300, 2))
    batch = decompose(machine, q, dq, ddq, F)
    for j in (0, 255, 256, 299):
        single = evaluate(machine, q[j], dq[j], ddq[j], F[j])
        np.testing.assert_allclose(batch.tau[j], single["tau"], rtol=1e-14, atol=1e-9)
        np.testing.assert_allclose(
            batch.P[j], single["P"].transpose(1, 2, 3, 0), rtol=1e-14, atol=1e-9
        )
        np.testing.assert_allclose(batch.sources[j], single["sources"], rtol=1e-14, atol=1e-9)
