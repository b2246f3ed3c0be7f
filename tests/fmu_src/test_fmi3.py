"""The FMI 3.0 build: the same core, variable table and CasADi code as the FMI 2.0
build, switched by ``fmi_version=3``. It validates in fmpy, exports exactly the fmi3 functions,
gives the same outputs as the FMI 2.0 FMU and the Python reference, rebuilds from
``sources/buildDescription.xml`` with fmpy's CMake build into a binary that loads, and its FMU
state survives serialization."""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from models.fmu.build import fmu_files
from models.fmu.model_description import FMI3_TYPES, time_vr
from models.fmu.registry import unit_model
from models.machine import load_machine
from tests.helpers.compliant_base import compliant_base_record
from tests.helpers.fmu_support import (
    assert_matches,
    build,
    exported_symbols,
    fmpy_outputs,
    strip_binary,
)
from tests.helpers.fmu_toy import toy_inputs, toy_model

H = 0.005


def _fmi3_function_names() -> set[str]:
    """Every function the FMI 3.0 standard header (as fmpy ships it) declares."""
    from models.fmu.build import standard_headers_dir

    text = (standard_headers_dir() / "fmi3Functions.h").read_text()
    return {line.split()[-1].rstrip(";") for line in text.splitlines()
            if line.startswith("FMI3_Export")}


@pytest.fixture(scope="module")
def toy():
    return toy_model()


@pytest.fixture(scope="module")
def built(toy, tmp_path_factory):
    return {version: build(toy, version) for version in (2, 3)}


@pytest.fixture(scope="module")
def record():
    return toy_inputs(4000)


def test_both_versions_validate_in_fmpy(built):
    for fmu, _ in built.values():
        assert validate_fmu(str(fmu)) == []


def test_every_fmi3_function_and_nothing_else_is_exported(toy, built):
    library = built[3][1] / "binaries" / "x86_64-linux" / f"{toy.identifier}.so"
    names = _fmi3_function_names()
    assert len(names) == 75
    assert exported_symbols(library) == names


def test_fmi3_description_states_the_same_table(toy, built):
    root = ET.parse(built[3][1] / "modelDescription.xml").getroot()
    assert root.get("fmiVersion") == "3.0"
    assert root.get("instantiationToken") == fmu_files(toy, 3).guid
    cosim = root.find("CoSimulation")
    assert float(cosim.get("fixedInternalStepSize")) == toy.step_size
    assert cosim.get("hasEventMode") == "false"
    assert cosim.get("canSerializeFMUState") == "true"
    assert float(root.find("DefaultExperiment").get("stepSize")) == toy.step_size
    variables = list(root.find("ModelVariables"))
    assert variables[0].get("causality") == "independent"
    assert int(variables[0].get("valueReference")) == time_vr(toy) == len(toy.variables)
    for vr, (element, v) in enumerate(zip(variables[1:], toy.variables, strict=True)):
        assert element.tag == FMI3_TYPES[v.type]
        assert (element.get("name"), int(element.get("valueReference"))) == (v.name, vr)
        assert element.get("causality") == v.causality
        assert element.get("variability") == v.resolved_variability
        assert element.get("description") == v.description
    assert {u.get("name") for u in root.find("UnitDefinitions")} >= {
        v.unit for v in toy.variables if v.unit and v.type == "Real"}
    vr = {v.name: i for i, v in enumerate(toy.variables)}
    structure = root.find("ModelStructure")
    assert [int(e.get("valueReference")) for e in structure.findall("Output")] == [
        vr[v.name] for v in toy.outputs]
    initial = {int(e.get("valueReference")): e.get("dependencies").split()
               for e in structure.findall("InitialUnknown")}
    # same dependencies as the FMI 2.0 description (there by 1-based index)
    assert initial[vr["pos"]] == [str(vr["y0"])]
    assert str(vr["force"]) in initial[vr["selected"]]


def test_fmi3_and_fmi2_give_identical_outputs_equal_to_python(toy, built, record):
    names = [v.name for v in toy.outputs]
    two = fmpy_outputs(built[2][0], toy, record)
    three = fmpy_outputs(built[3][0], toy, record)
    np.testing.assert_array_equal(three, two)
    assert_matches(three[1:], toy.simulate(record), names, tol=0.0)


def test_build_description_rebuilds_a_binary_that_loads_and_runs(toy, built, record, tmp_path):
    from fmpy.build import build_platform_binary

    source_only = strip_binary(built[3][0], tmp_path / f"{toy.identifier}-fmi3.fmu")
    unzipped = tmp_path / "unzipped"
    extract(str(source_only), unzipdir=str(unzipped))
    description = read_model_description(str(unzipped))
    assert not (unzipped / "binaries").exists()
    assert description.buildConfigurations[0].sourceFileSets[0].preprocessorDefinitions == []
    build_platform_binary(unzipped.resolve())
    library = unzipped / "binaries" / "x86_64-linux" / f"{toy.identifier}.so"
    assert exported_symbols(library) == _fmi3_function_names()  # plain names: no prefix
    n = 1000
    assert_matches(fmpy_outputs(unzipped, toy, record[:n])[1:], toy.simulate(record[:n]),
                   [v.name for v in toy.outputs], tol=0.0)


def _slave(unzipped: Path, name: str) -> FMU3Slave:
    description = read_model_description(str(unzipped))
    slave = FMU3Slave(guid=description.guid, unzipDirectory=str(unzipped),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    return slave


def _run(slave: FMU3Slave, toy, u: np.ndarray, first: int) -> np.ndarray:
    vr = {v.name: i for i, v in enumerate(toy.variables)}
    rows = []
    for k, (force, hold) in enumerate(u, start=first):
        slave.setFloat64([vr["force"]], [float(force)])
        slave.setBoolean([vr["hold"]], [bool(hold > 0.5)])
        _, _, _, last = slave.doStep(k * H, H)
        assert last == pytest.approx((k + 1) * H, rel=1e-12)
        rows.append([*slave.getFloat64([vr["pos"], vr["vel"], vr["selected"]]),
                     *slave.getInt32([vr["count"]]), *slave.getBoolean([vr["saturated"]])])
    return np.array(rows, dtype=float)


def test_serialized_fmu_state_continues_bit_for_bit_in_a_fresh_instance(toy, built, record):
    unzipped = built[3][1]
    slave = _slave(unzipped, "first")
    _run(slave, toy, record[:300], 0)
    state = slave.getFMUState()
    blob = slave.serializeFMUState(state)
    slave.freeFMUState(state)
    assert blob[:8] == b"CASFMUST" and struct.unpack_from("<I", blob, 8)[0] == 3
    first = _run(slave, toy, record[300:600], 300)
    assert slave.getFloat64([time_vr(toy)]) == [pytest.approx(600 * H, rel=1e-12)]
    fresh = _slave(unzipped, "fresh")
    restored = fresh.deserializeFMUState(blob)
    fresh.setFMUState(restored)
    fresh.freeFMUState(restored)
    np.testing.assert_array_equal(_run(fresh, toy, record[300:600], 300), first)
    np.testing.assert_array_equal(first, toy.simulate(record[:600])[300:])
    slave.freeInstance()
    fresh.freeInstance()


def test_the_fmi3_build_holds_only_fmi3_sources(unit_fmu):
    path = unit_fmu("SalientSeat", 3)
    assert path.name == "SalientSeat-fmi3.fmu"
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
    assert {"sources/buildDescription.xml", "sources/fmi3_cosim.c", "sources/fmi3FunctionTypes.h",
            "binaries/x86_64-linux/SalientSeat.so"} <= names
    assert not any("fmi2" in n for n in names)


# ---------------------------------------------------------------------------------------------
# The real units


@pytest.fixture(scope="module")
def machine():
    return load_machine()


@pytest.mark.parametrize("identifier", ["SalientSeat", "ExcavatorPlant"])
def test_units_in_fmi3_validate(machine, identifier, tmp_path):
    model = unit_model(identifier, machine)
    fmu, _ = build(model, 3)
    assert validate_fmu(str(fmu)) == []


def test_salient_seat_fmi3_equals_fmi2_and_python_over_40_s(machine, tmp_path):
    seat = unit_model("SalientSeat", machine)
    rec = compliant_base_record(machine, 40.0, 1.0)
    u = np.column_stack([rec.q, rec.F, rec.dq[:, 0]])
    names = [v.name for v in seat.outputs]
    three = fmpy_outputs(build(seat, 3)[0], seat, u)
    two = fmpy_outputs(build(seat, 2)[0], seat, u)
    np.testing.assert_array_equal(three, two)
    assert_matches(three[1:], seat.simulate(u), names)
    assert np.ptp(three[:, names.index("seat_alpha")]) > 0
