"""The exporter (models/fmu/build.py, models/fmu/model_description.py) on the toy unit: the FMU
validates, runs in fmpy and libcosim exactly as the Python reference, rebuilds from its
sources, exports only the fmi2 functions, and is rebuilt only when its inputs change."""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from harness import cli
from models.fmu import registry as units
from models.fmu.build import build_fmu, fmu_files, fmu_guid
from models.fmu.model_description import (
    GRID_TOLERANCE,
    LOG_CATEGORIES,
    MAX_COMMUNICATION_STEP,
    TIME_TOLERANCE,
    parse_unit,
)
from tests.helpers.fmu_support import (
    assert_matches,
    build,
    exported_symbols,
    fmpy_outputs,
    libcosim_outputs,
    strip_binary,
)
from tests.helpers.fmu_toy import toy_inputs, toy_model

FMI2_FUNCTIONS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger",
    "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
    "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2EnterEventMode", "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode", "fmi2CompletedIntegratorStep", "fmi2SetTime",
    "fmi2SetContinuousStates", "fmi2GetDerivatives", "fmi2GetEventIndicators",
    "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates",
    "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives", "fmi2DoStep",
    "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus",
}

N_STEPS = 8000


@pytest.fixture(scope="module")
def toy():
    return toy_model()


@pytest.fixture(scope="module")
def toy_fmu(toy, tmp_path_factory):
    return build(toy)


@pytest.fixture(scope="module")
def record():
    return toy_inputs(N_STEPS)


def _description(unzipped) -> ET.Element:
    return ET.parse(unzipped / "modelDescription.xml").getroot()


def test_fmpy_validation_finds_no_problem(toy_fmu):
    assert validate_fmu(str(toy_fmu[0])) == []


def test_model_description_states_the_table(toy, toy_fmu):
    root = _description(toy_fmu[1])
    assert root.get("fmiVersion") == "2.0"
    assert root.get("guid") == fmu_guid(toy_fmu[0])
    assert "salient-seat" in root.get("generationTool")
    cosim = root.find("CoSimulation")
    for flag in ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate",
                 "canSerializeFMUstate"):
        assert cosim.get(flag) == "true"
    assert cosim.get("modelIdentifier") == toy.identifier
    assert float(root.find("DefaultExperiment").get("stepSize")) == toy.step_size
    assert "any size 0 <= h <= 3600 s" in root.get("description")
    step = root.find("VendorAnnotations/Tool/InternalStep")
    assert float(step.get("size")) == toy.step_size
    assert float(step.get("maxCommunicationStep")) == MAX_COMMUNICATION_STEP
    assert [c.get("name") for c in root.find("LogCategories")] == [
        *(c.name for c in LOG_CATEGORIES), "logAll"]

    scalars = root.find("ModelVariables").findall("ScalarVariable")
    assert [s.get("name") for s in scalars] == [v.name for v in toy.variables]
    units_defined = {u.get("name") for u in root.find("UnitDefinitions")}
    for vr, (scalar, v) in enumerate(zip(scalars, toy.variables, strict=True)):
        assert int(scalar.get("valueReference")) == vr
        assert scalar.get("description") == v.description
        assert scalar.get("causality") == v.causality
        assert scalar.get("variability") == v.resolved_variability
        assert scalar.get("initial") == {"parameter": "exact", "output": "calculated"}.get(
            v.causality)
        typed = scalar[0]
        assert typed.tag == v.type
        assert (typed.get("start") is not None) == (v.causality != "output")
        if v.unit:
            assert typed.get("unit") in units_defined
        if v.min is not None:
            assert float(typed.get("min")) == v.min

    index = {v.name: i + 1 for i, v in enumerate(toy.variables)}
    outputs = root.find("ModelStructure/Outputs")
    assert [int(u.get("index")) for u in outputs] == [index[v.name] for v in toy.outputs]
    assert all(u.get("dependencies") == "" for u in outputs)
    initial = {int(u.get("index")): u.get("dependencies").split()
               for u in root.find("ModelStructure/InitialUnknowns")}
    assert initial[index["pos"]] == [str(index["y0"])]
    assert initial[index["count"]] == []
    assert str(index["force"]) in initial[index["selected"]]
    assert str(index["hold"]) not in initial[index["selected"]]


def test_units_are_parsed_into_base_units():
    assert parse_unit("N.m.s/rad") == ({"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0)
    assert parse_unit("1/(s.rad)") == ({"s": -1, "rad": -1}, 1.0)
    assert parse_unit("rad/s2") == ({"rad": 1, "s": -2}, 1.0)
    assert parse_unit("kg.m2") == ({"kg": 1, "m": 2}, 1.0)
    exponents, factor = parse_unit("l/min", {"l": "0.001 m3"})
    assert exponents == {"m": 3, "s": -1} and factor == pytest.approx(1e-3 / 60)
    with pytest.raises(ValueError, match="unknown symbol 'furlong'"):
        parse_unit("furlong/s")


def test_only_fmi2_functions_are_exported(toy, toy_fmu):
    library = toy_fmu[1] / "binaries" / "linux64" / f"{toy.identifier}.so"
    assert exported_symbols(library) == FMI2_FUNCTIONS


def test_fmu_carries_generated_and_generic_sources(toy, toy_fmu):
    with zipfile.ZipFile(toy_fmu[0]) as archive:
        names = set(archive.namelist())
    for name in ("fmi2_cosim.c", "fmu_core.c", "model.c", "model_config.h", "model_variables.h",
                 f"{toy.identifier}_casadi.inc", "fmi2_entry_points.h", "fmi2FunctionTypes.h"):
        assert f"sources/{name}" in names
    assert f"binaries/linux64/{toy.identifier}.so" in names
    config = (toy_fmu[1] / "sources" / "model_config.h").read_text()
    assert f"#define MODEL_INIT {toy.identifier}_init" in config
    assert f"#define MODEL_STEP {toy.identifier}_step" in config
    assert "#define VR_force 7u" in config


def test_fmpy_run_equals_python_reference(toy, toy_fmu, record):
    reference = toy.simulate(record)
    result = fmpy_outputs(toy_fmu[0], toy, record)
    names = [v.name for v in toy.outputs]
    assert_matches(result[:1], reference[:1], names)  # outputs at the start time: y(x0, u_0)
    assert_matches(result[1:], reference, names)
    assert np.ptp(reference[:, 3]) > 0 and np.ptp(reference[:, 4]) > 0  # Integer/Boolean move


def test_libcosim_run_equals_python_reference(toy, toy_fmu, record):
    n = 2000
    reference = toy.simulate(record[:n])
    assert_matches(libcosim_outputs(toy_fmu[0], toy, record[:n]), reference,
                   [v.name for v in toy.outputs])


def test_source_fmu_rebuilds_with_fmpy_and_gives_the_same_outputs(toy, toy_fmu, record,
                                                                  tmp_path):
    from fmpy import extract
    from fmpy.build import build_platform_binary

    source_only = strip_binary(toy_fmu[0], tmp_path / f"{toy.identifier}.fmu")
    unzipped = tmp_path / "unzipped"
    extract(str(source_only), unzipdir=str(unzipped))
    assert not (unzipped / "binaries").exists()
    build_platform_binary(unzipped.resolve())
    library = unzipped / "binaries" / "linux64" / f"{toy.identifier}.so"
    assert exported_symbols(library) == FMI2_FUNCTIONS
    n = 2000
    result = fmpy_outputs(unzipped, toy, record[:n])
    assert_matches(result[1:], toy.simulate(record[:n]), [v.name for v in toy.outputs])


def test_guid_is_a_deterministic_hash_of_the_inputs(toy):
    first, second = fmu_files(toy), fmu_files(toy_model())
    assert first.guid == second.guid and first.files == second.files
    changed = dataclasses.replace(
        toy, parameters=(dataclasses.replace(toy.parameters[0], start=7.0), *toy.parameters[1:]))
    assert fmu_files(changed).guid != first.guid
    assert first.guid in first.files["sources/model_config.h"]


def test_build_skips_a_current_fmu_and_rebuilds_a_stale_one(toy, tmp_path):
    fmu = build_fmu(toy, tmp_path / "dist", tmp_path / "build")
    stamp = fmu.stat().st_mtime_ns
    again = build_fmu(toy, tmp_path / "dist", tmp_path / "build")
    assert again == fmu and fmu.stat().st_mtime_ns == stamp
    changed = dataclasses.replace(
        toy, parameters=(*toy.parameters[:3], dataclasses.replace(toy.parameters[3], start=0.2),
                         *toy.parameters[4:]))
    rebuilt = build_fmu(changed, tmp_path / "dist", tmp_path / "build")
    assert rebuilt == fmu and fmu_guid(fmu) == fmu_files(changed).guid
    assert not list((tmp_path / "dist").glob(".*"))  # no partial files left behind


def test_units_registry_knows_its_units():
    assert units.unit_factory("SalientSeat").__name__ == "seat_filter_model"
    with pytest.raises(KeyError, match="no co-simulation unit"):
        units.unit_factory("Unknown")


def test_build_command_is_registered():
    assert "harness.commands.build_fmu" in cli.COMMANDS


def test_sources_of_two_fmus_link_into_one_binary(toy, tmp_path):
    """With FMI2_FUNCTION_PREFIX (source-code FMU use), nothing of two FMUs' C clashes."""
    import shutil
    import subprocess

    compiler = shutil.which("cc") or shutil.which("gcc")
    objects = []
    for model in (toy, toy_model("OtherToy")):
        _, unzipped = build(model)
        for name in ("fmi2_cosim.c", "fmu_core.c", "model.c"):
            obj = tmp_path / f"{model.identifier}-{name}.o"
            subprocess.run([compiler, "-O1", "-fPIC", "-std=c99", "-Wall", "-Wextra", "-Werror",
                            f"-DFMI2_FUNCTION_PREFIX={model.identifier}_",
                            "-I", str(unzipped / "sources"), "-c",
                            str(unzipped / "sources" / name), "-o", str(obj)], check=True)
            objects.append(str(obj))
    library = tmp_path / "both.so"
    subprocess.run([compiler, "-shared", "-Wl,--no-undefined", *objects, "-o", str(library),
                    "-lm"], check=True)
    symbols = exported_symbols(library)
    assert {"ToyFilter_fmi2DoStep", "OtherToy_fmi2DoStep"} <= symbols


def test_the_generated_headers_carry_the_python_definitions(toy):
    """The C takes its step semantics, log categories, held-input flag and ordered pairs from
    the generated headers, made from models/fmu/model_description.py and the StepModel."""
    unit = dataclasses.replace(toy, ordered=(("y0", "limit"),), held_input_flag=2)
    files = fmu_files(unit).files
    config, table = files["sources/model_config.h"], files["sources/model_variables.h"]
    defines = dict(re.findall(r"^#define (\w+) (\S+)", config, re.M))
    assert float.fromhex(defines["MODEL_GRID_TOLERANCE"]) == GRID_TOLERANCE
    assert float.fromhex(defines["MODEL_TIME_TOLERANCE"]) == TIME_TOLERANCE
    assert float.fromhex(defines["MODEL_MAX_STEP_SIZE"]) == MAX_COMMUNICATION_STEP
    assert defines["MODEL_HELD_FLAG"] == "2" and defines["MODEL_N_ORDERED"] == "1"
    assert re.search(r"#define FMU_LOG_NAMES (.*)", config).group(1) == ", ".join(
        f'"{c.name}"' for c in LOG_CATEGORIES)
    for bit, category in enumerate(LOG_CATEGORIES):
        assert f"#define {category.macro} (1u << {bit})" in config
    vr = {v.name: i for i, v in enumerate(unit.variables)}
    assert f"{{{vr['y0']}u, {vr['limit']}u, 0u}}, /* y0 < limit */" in table
    assert "#define MODEL_HELD_FLAG -1" in fmu_files(toy).files["sources/model_config.h"]
