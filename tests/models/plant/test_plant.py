"""The excavator plant: energy, equilibrium, modes, convergence, truth acceleration, noise."""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from functools import cache

import casadi as ca
import numpy as np
import pytest

from harness.scenario import load_scenario
from harness.simulation.direct import run_plant
from harness.simulation.events import flag_runs
from models.conditioning.offline import nine_point_derivative
from models.machine import DEFAULT_MACHINE, MachineFileError, load_machine, machine_from_dict
from models.machine_parameters import spring_ranges
from models.mechanics.chain import chain_parameter_symbols, link_lagrangians
from models.plant.model import (
    output_names,
    plant_functions,
    plant_model,
    plant_modes,
    plant_state_layout,
)
from models.plant.sensors import MODULUS, lcg_next

MACHINE = load_machine()
MODEL = plant_model(MACHINE)
LAYOUT = plant_state_layout(MACHINE.n)
COLUMNS = {name: i for i, name in enumerate(output_names(MACHINE.n))}


@cache
def _run(name: str, duration: float | None = None, substeps: int = 10):
    scenario = load_scenario(name)
    if duration is not None:
        scenario = dataclasses.replace(scenario, duration=duration)
    return run_plant(scenario, substeps=substeps)


def _simulate_states(x0: np.ndarray, p: np.ndarray, steps: int) -> np.ndarray:
    """States after each of ``steps`` steps with zero commands, from ``x0`` (CasADi's VM)."""
    _, c = MODEL.init(p)
    run = MODEL.step.mapaccum(steps)
    xs, _ = run(x0, np.zeros((MACHINE.n - 1, steps)), p, c)
    return np.asarray(xs).T


def _mass_centres(q: np.ndarray) -> np.ndarray:
    """Mass centres of every link by hand (models/README.md §2), shape (n, 2)."""
    point = np.zeros(2)
    phi = 0.0
    out = []
    for link, qi in zip(MACHINE.links, q, strict=True):
        phi += qi
        rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        out.append(point + rot @ np.array(link.c))
        point = point + rot @ np.array(link.a)
    return np.array(out)


def _kinetic_energy_function() -> ca.Function:
    """Σ K_i from the chain's link Lagrangians: K = L + P, P by the mass centres."""
    params = chain_parameter_symbols(MACHINE.n)
    q = ca.SX.sym("q", MACHINE.n)
    dq = ca.SX.sym("dq", MACHINE.n)
    lagrangian = sum(link_lagrangians(q, dq, params))
    at_rest = ca.substitute(lagrangian, dq, ca.SX.zeros(MACHINE.n))
    return ca.Function("kinetic", [q, dq, params.p], [lagrangian - at_rest])


def test_energy_is_conserved_with_hydraulics_locked_soil_off_and_no_damping():
    """Valves closed (v = 0 stays 0), relief out of reach, c_b = c_h = 0, tip in the air,
    tracks long enough to stay in full contact (the ground is then the linear spring):
    kinetic + gravity + base spring + oil-column springs is constant. Tolerance: 1e-6 of the
    disturbance's energy (the energy above rest) over 2 s; what remains is RK4's own numerical
    damping of the 24 Hz bucket mode at 0.5 ms sub-steps, about (ωh)⁶/72 per sub-step."""
    overrides = {"c_b": 0.0, "soil_on": 0.0, "track_length": 1e3}
    for j in range(2, MACHINE.n + 1):
        overrides |= {f"c_h[{j}]": 0.0, f"tau_relief[{j}]": 1e15}
    p = MODEL.parameter_vector(overrides)
    rest = np.asarray(MODEL.init(p)[0]).ravel()
    x0 = rest.copy()
    x0[0] += 0.004
    x0[LAYOUT.slices["dq"]] += [0.0, 0.05, -0.08, 0.2]
    xs = np.vstack([rest, x0, _simulate_states(x0, p, 400)])
    kinetic = _kinetic_energy_function()
    index = {v.name: i for i, v in enumerate(MODEL.parameters)}
    k_h = np.array([p[index[f"k_h[{j}]"]] for j in range(2, MACHINE.n + 1)])
    energies = []
    for x in xs:
        q, dq, s = x[LAYOUT.slices["q"]], x[LAYOUT.slices["dq"]], x[LAYOUT.slices["s"]]
        gravity = MACHINE.gravity * float(MACHINE.m @ _mass_centres(q)[:, 1])
        springs = 0.5 * MACHINE.base.k_b * (q[0] - MACHINE.base.q1_rest) ** 2 \
            + 0.5 * float(k_h @ s**2)
        energies.append(float(kinetic(q, dq, MACHINE.chain_parameters())) + gravity + springs)
    rest_energy, energies = energies[0], np.array(energies[1:])
    disturbance = energies[0] - rest_energy
    assert disturbance > 100.0
    assert np.ptp(xs[1:, 0]) > 0.004  # it really moves
    assert np.abs(energies - energies[0]).max() < 1e-6 * disturbance


def test_at_rest_the_base_deflects_by_the_gravity_torque_over_k_b():
    """From an unloaded start (base spring relaxed, oil columns empty) the damped plant settles
    where k_b·(q1_rest − q1) equals the gravity torque about the pivot, by hand
    ``G_1 = g·Σ m_i x_ci`` (every link's weight times its mass centre's lever), and each oil
    column carries its joint's gravity torque. Damping (which does not move the equilibrium)
    is raised tenfold so that 8 s settle it to round-off."""
    damping = {"c_b": 10 * MACHINE.base.c_b}
    for j in range(2, MACHINE.n + 1):
        damping[f"c_h[{j}]"] = 10 * MODEL.default_parameters()[
            [v.name for v in MODEL.parameters].index(f"c_h[{j}]")]
    p = MODEL.parameter_vector(damping)
    x0 = np.asarray(MODEL.init(p)[0]).ravel()
    x0[0] = MACHINE.base.q1_rest
    x0[LAYOUT.slices["s"]] = 0.0
    xs = _simulate_states(x0, p, 1600)
    q = xs[-1, LAYOUT.slices["q"]]
    gravity_torque = MACHINE.gravity * float(MACHINE.m @ _mass_centres(q)[:, 0])
    expected = MACHINE.base.q1_rest - gravity_torque / MACHINE.base.k_b
    assert abs(expected) > 3e-3
    assert q[0] == pytest.approx(expected, rel=1e-6)
    assert np.abs(xs[-1, LAYOUT.slices["dq"]]).max() < 1e-7


def test_init_is_at_rest():
    """``init`` preloads the base and the oil columns: nothing moves over 1 s."""
    y = MODEL.simulate(np.zeros((200, MACHINE.n - 1)))
    ddq = y[:, [COLUMNS[f"true_ddq{k}"] for k in range(1, MACHINE.n + 1)]]
    dq = y[:, [COLUMNS[f"true_dq{k}"] for k in range(1, MACHINE.n + 1)]]
    assert np.abs(ddq).max() < 1e-8
    assert np.abs(dq).max() < 1e-10


def test_boom_mode_lies_in_the_4_to_5_hz_band():
    """Linearised at q_nominal, the plant has a mode in 4–5 Hz in which the boom moves most."""
    modes = plant_modes(MACHINE)
    boom = [m for m in modes if 4.0 <= m.frequency_hz <= 5.0 and m.joint == 2]
    assert len(boom) == 1, modes
    assert 0.05 < boom[0].damping_ratio < 0.5


@pytest.mark.parametrize("name", ["paper_cycle", "bucket_impact"])
def test_halving_the_internal_step_changes_the_outputs_very_little(name):
    """0.5 ms vs 0.25 ms sub-steps over the first 10 s (a dig, an impact on hard ground).
    Tolerance: 2e-5 of each truth signal's range (measured: 2.4e-6 for the arm's acceleration
    where the teeth enter the loam, 8.7e-6 for it at the impact on gravel; RK4's error falls
    sixteen-fold or more per halving)."""
    tolerance = 2e-5
    coarse = _run(name, 10.0, 10).signals
    fine = _run(name, 10.0, 20).signals
    assert fine["ground_contact"].any()
    for column in [c for c in output_names(MACHINE.n) if c.startswith("true_")]:
        scale = max(np.abs(fine[column]).max(), 1e-9)
        assert np.abs(coarse[column] - fine[column]).max() < tolerance * scale, column


def test_true_ddq_is_the_time_derivative_of_true_dq():
    """The nine-point derivative of true_dq matches true_ddq in free motion (before the dig) to
    1e-3 of the record's largest |true_ddq| (measured ≤ 4.8e-4: the stencil's own error where
    the 5 ms commands change the valves' rates), and over the dig to 0.3 % r.m.s. (measured
    ≤ 0.09 %) away from the 25 ms around the teeth's entry into the ground and their exit,
    where the contact force steps to the bearing force within a sample (a step the 200 Hz
    stencil cannot resolve); a one-sample shift of true_ddq is a hundred times worse (measured
    ≥ 320×): the two describe the same instants."""
    s = _run("paper_cycle", 12.0).signals
    t = s["t"].to_numpy()
    edges = [e for run in flag_runs(t, s["ground_contact"].to_numpy()) for e in run]
    assert len(edges) == 2
    free = t < edges[0] - 0.025
    steps = np.zeros(t.size, dtype=bool)
    for edge in edges:
        steps |= np.abs(t - edge) <= 0.025
    kept = ~steps[4:-4]
    for k in range(1, MACHINE.n + 1):
        ddq = s[f"true_ddq{k}"].to_numpy()
        estimate = nine_point_derivative(s[f"true_dq{k}"].to_numpy(), 0.005)
        error = np.abs(estimate - ddq)[4:-4]
        scale = np.abs(ddq).max()
        assert error[free[4:-4]].max() < 1e-3 * scale, k
        rms_error = np.sqrt(np.mean(error[kept] ** 2))
        assert rms_error < 3e-3 * np.sqrt(np.mean(ddq**2)), k
        shifted = np.abs(estimate[5:-4] - ddq[4:-5])
        assert np.sqrt(np.mean(shifted**2)) > 100 * rms_error, k
        assert scale > 0.1


def test_minstd_matches_its_published_check_value():
    """C++'s ``std::minstd_rand`` (multiplier 48271) from state 1: the 10 000th value is
    399 268 537 (ISO C++ [rand.predef])."""
    x = ca.SX.sym("x")
    step = ca.Function("minstd", [x], [lcg_next(x)])
    value = 1.0
    for _ in range(10000):
        value = float(step(value))
    assert value == 399268537.0
    assert value < MODULUS


def test_same_seed_same_signals_different_seed_different_noise():
    """Two runs with seed 1 agree bit for bit; seed 2's encoder noise is another draw with the
    same statistics (zero mean, the set standard deviation) and uncorrelated with seed 1's."""
    u = np.zeros((2000, MACHINE.n - 1))
    y1 = MODEL.simulate(u, MODEL.parameter_vector({"seed": 1}))
    y1_again = MODEL.simulate(u, MODEL.parameter_vector({"seed": 1}))
    y2 = MODEL.simulate(u, MODEL.parameter_vector({"seed": 2}))
    np.testing.assert_array_equal(y1, y1_again)
    sigma = MODEL.default_parameters()[[v.name for v in MODEL.parameters].index("sigma_encoder")]
    noises = []
    for y in (y1, y2):
        noise = y[:, COLUMNS["q3"]] - y[:, COLUMNS["true_q3"]]
        assert abs(noise.mean()) < 4 * sigma / math.sqrt(noise.size)
        assert noise.std() == pytest.approx(sigma, rel=0.05)
        noises.append(noise)
    assert not np.array_equal(noises[0], noises[1])
    assert abs(np.corrcoef(noises[0], noises[1])[0, 1]) < 0.08
    imu = y1[:, COLUMNS["omega_seat"]] - y1[:, COLUMNS["true_dq1"]]
    bias = MODEL.default_parameters()[[v.name for v in MODEL.parameters].index("imu_bias")]
    assert imu.mean() == pytest.approx(bias, abs=4 * 2e-3 / math.sqrt(imu.size))


def test_payload_on_the_link_at_the_tip_weighs_like_the_weight_on_the_tip():
    """A point mass at the tip (``payload_on_link = 1``, centre = the bucket's ``a``) needs the
    same static joint torques as its weight acting on the tip; either way init is at rest."""
    f = plant_functions(MACHINE)
    q = np.array(MACHINE.base.q_nominal)
    on_tip = MODEL.parameter_vector({"payload_init": 500.0, "payload_on_link": 0.0})
    on_link = MODEL.parameter_vector({"payload_init": 500.0, "payload_on_link": 1.0,
                                      "payload_c[1]": MACHINE.links[-1].a[0],
                                      "payload_c[2]": MACHINE.links[-1].a[1]})
    np.testing.assert_allclose(np.asarray(f.statics(q, 500.0, on_link)).ravel(),
                               np.asarray(f.statics(q, 500.0, on_tip)).ravel(), rtol=1e-12)
    extra = 500.0 * MACHINE.gravity * (MACHINE.links[-1].a[0] * math.cos(q.sum())
                                       - MACHINE.links[-1].a[1] * math.sin(q.sum()))
    empty = np.asarray(f.statics(q, 0.0, on_tip)).ravel()
    assert float(f.statics(q, 500.0, on_tip)[-1]) - empty[-1] == pytest.approx(extra)
    for p in (on_tip, on_link):
        y = MODEL.simulate(np.zeros((100, MACHINE.n - 1)), p)
        ddq = y[:, [COLUMNS[f"true_ddq{k}"] for k in range(1, MACHINE.n + 1)]]
        assert np.abs(ddq).max() < 1e-8
        assert y[-1, COLUMNS["true_payload"]] == pytest.approx(500.0)


@pytest.mark.parametrize("links", [2, 3])
def test_shorter_chains_build_and_rest(links):
    """The plant works for any n ≥ 2: a boom-only and a boom-arm machine, hydraulics derived."""
    data = tomllib.loads(DEFAULT_MACHINE.read_text())
    data["links"] = data["links"][:links]
    data["base"]["q_nominal"] = data["base"]["q_nominal"][:links]
    del data["hydraulics"]
    machine = machine_from_dict(data, f"{links}-link")
    model = plant_model(machine)
    assert model.n_x == plant_state_layout(links).size
    y = model.simulate(np.zeros((100, links - 1)))
    names = output_names(links)
    ddq = y[:, [names.index(f"true_ddq{k}") for k in range(1, links + 1)]]
    assert np.abs(ddq).max() < 1e-8


@pytest.mark.parametrize("springs", ["stiffness", "all"])
def test_the_sub_step_resolves_the_springs_up_to_their_declared_maxima(springs):
    """bucket_impact's first 10 s with every spring (the ground's and the oil columns') at its
    declared maximum, or also every damper at its own: halving the 0.5 ms sub-step changes each
    truth output by less than 2 % of its range (measured 1.3 % for the tracks' contact share,
    stiffness alone; 5e-4 with the dampers); ten times stiffer, beyond the declared range, by
    more than half of it (measured 185 %): the range ends where the fixed sub-step stops
    resolving the plant."""
    scenario = dataclasses.replace(load_scenario("bucket_impact"), duration=10.0)
    ranges = spring_ranges(MACHINE)

    def change(scale: float) -> float:
        overrides = {name: (scale if name.startswith("k_") else 1.0) * high
                     for name, (_, high) in ranges.items()
                     if springs == "all" or name.startswith("k_")}
        coarse = run_plant(scenario, 10, overrides).signals
        fine = run_plant(scenario, 20, overrides).signals
        return max(np.abs(coarse[c] - fine[c]).max() / max(np.abs(fine[c]).max(), 1e-9)
                   for c in output_names(MACHINE.n) if c.startswith("true_"))

    assert change(1.0) < 0.02
    if springs == "stiffness":
        assert change(10.0) > 0.5


def test_a_machine_whose_own_spring_the_sub_step_cannot_resolve_is_refused_by_field():
    """A machine file whose bucket's oil column is stiffer than the plant's rule allows (the
    bucket alone on it above 30 Hz) builds no plant: the message names the file, the table,
    the entry and the maximum."""
    data = tomllib.loads(DEFAULT_MACHINE.read_text())
    high = spring_ranges(MACHINE)["k_h[4]"][1]
    data["hydraulics"]["stiffness"][2] = 2.0 * high
    machine = machine_from_dict(data, "stiff.toml")
    with pytest.raises(MachineFileError, match=re.escape(
            f"stiff.toml: [hydraulics] stiffness, entry 3 (bucket, the plant's k_h[4]) ="
            f" {2.0 * high:g} N.m/rad is beyond what the plant's fixed sub-step resolves:"
            f" expected at most {high:g}")):
        plant_model(machine)
