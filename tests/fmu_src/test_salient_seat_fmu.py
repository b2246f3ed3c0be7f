"""SalientSeat.fmu (and ExcavatorPlant.fmu) as the exporter builds them: valid, and equal to the
Python evaluation of the same CasADi step function in fmpy and libcosim."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from harness.scenario import load_scenario
from harness.signals import seat_input_columns
from harness.simulation.direct import run_plant
from models.fmu.registry import unit_model
from models.machine import load_machine
from tests.helpers.compliant_base import compliant_base_record
from tests.helpers.fmu_support import (
    assert_matches,
    build,
    fmpy_outputs,
    libcosim_outputs,
    open_slave,
    run_slave,
    start,
)
from tests.helpers.machines import write_site_scenario

N_STEPS = 8000  # 40 s at 5 ms


@pytest.fixture(scope="module")
def machine():
    return load_machine()


@pytest.fixture(scope="module")
def seat(machine):
    return unit_model("SalientSeat", machine)


@pytest.fixture(scope="module")
def seat_fmu(seat, tmp_path_factory):
    return build(seat)


@pytest.fixture(scope="module")
def record(machine):
    rec = compliant_base_record(machine, N_STEPS * 0.005, 1.0)
    return np.column_stack([rec.q, rec.F, rec.dq[:, 0]])


def test_salient_seat_validates(seat_fmu):
    assert validate_fmu(str(seat_fmu[0])) == []


def test_salient_seat_variables_follow_the_spec(seat):
    names = {v.name for v in seat.variables}
    for name in ("q[1]", "F_x", "F_y", "omega_seat", "seat_alpha", "seat_omega", "seat_theta",
                 "tau[1]", "tau_ex[1]", "alpha_total", "alpha_imu", "status", "cond_pass_hz",
                 "cond_stop_hz"):
        assert name in names
    assert all(v.description for v in seat.variables)


def test_salient_seat_in_fmpy_equals_python_over_40_s(seat, seat_fmu, record):
    reference = seat.simulate(record)
    result = fmpy_outputs(seat_fmu[0], seat, record)
    names = [v.name for v in seat.outputs]
    assert_matches(result[1:], reference, names)
    assert np.ptp(reference[:, names.index("seat_alpha")]) > 0


def test_salient_seat_in_libcosim_equals_python(seat, seat_fmu, record):
    n = 1000
    assert_matches(libcosim_outputs(seat_fmu[0], seat, record[:n]), seat.simulate(record[:n]),
                   [v.name for v in seat.outputs])


def test_the_identifying_branch_in_fmpy_and_libcosim_equals_python(seat, seat_fmu, tmp_path):
    """With ``base_identify`` the FMU's C evaluates the step's other branch (the ground's
    identification): on paper_cycle's first 12 s over a ground twice the file's, where the
    estimate moves off the file's values, fmpy and libcosim give the Python evaluation's
    outputs (the FMI 3.0 build the FMI 2.0 one's, bit for bit), and the estimates are not the
    told ground's."""
    site = load_scenario(write_site_scenario(tmp_path, 2.0))
    site = dataclasses.replace(site, duration=12.0)
    u = run_plant(site).signals[seat_input_columns(load_machine().n)].to_numpy(float)
    parameters = {"base_identify": 1.0, "coupled": 1.0}
    reference = seat.simulate(u, seat.parameter_vector(parameters))
    names = [v.name for v in seat.outputs]
    two = fmpy_outputs(seat_fmu[0], seat, u, parameters)
    assert_matches(two[1:], reference, names)
    np.testing.assert_array_equal(fmpy_outputs(build(seat, 3)[0], seat, u, parameters), two)
    n = 1500
    assert_matches(libcosim_outputs(seat_fmu[0], seat, u[:n], parameters), reference[:n], names)
    told = seat.simulate(u)
    k_b = names.index("k_b_est")
    assert reference[-1, k_b] != told[-1, k_b]
    assert abs(reference[-1, k_b] / (2.0 * load_machine().base.k_b) - 1.0) < 0.1


def test_bad_inputs_pass_the_layer_unchanged_and_outputs_stay_finite(seat, seat_fmu, record):
    u = record[:600].copy()
    for j in range(u.shape[1]):
        u[100 + 40 * j, j] = np.nan
        u[110 + 40 * j, j] = np.inf
        u[120 + 40 * j, j] = -np.inf
        u[130 + 40 * j, j] = 1e30
    slave = open_slave(seat_fmu[1])
    try:
        start(slave)
        y = run_slave(slave, seat, u)
    finally:
        slave.fmu.freeInstance()
    reference = seat.simulate(u)
    np.testing.assert_array_equal(y, reference)
    assert np.isfinite(y).all()
    status = y[:, [v.name for v in seat.outputs].index("status")]
    assert status[100:].any()


def test_excavator_plant_validates(machine, tmp_path):
    model = unit_model("ExcavatorPlant", machine)
    fmu, _ = build(model)
    assert validate_fmu(str(fmu)) == []
