"""Scenario files: every shipped scenario loads; every error names file, field, expectation."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from harness.scenario import SCENARIOS_DIR, ScenarioError, load_scenario, scenario_names
from models.fmu.registry import unit_model
from models.machine import load_machine
from models.plant.sensors import NOISE_FIELDS, SensorNoise
from models.plant.soil import SOIL_FIELDS, Soil

SHIPPED = scenario_names()

BASE = """\
machine = "sk135sr5"
duration = 10.0
seed = 3

[start]
q_deg = [40.0, -100.0, -60.0]

[[timeline]]
t_start = 1.0
t_end = 3.0
q_deg = [17.2, -61.8, -35.4]

[[timeline]]
t_start = 4.0
t_end = 6.0
q_deg = [40.0, -100.0, -60.0]
"""


def write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_every_required_scenario_is_shipped():
    for name in ("paper_cycle", "clay_hard_dig", "sand_fast_cycle", "bucket_impact",
                 "fine_grading", "shift_10min"):
        assert name in SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenarios_load(name):
    scenario = load_scenario(name)
    assert scenario.moves()
    assert all(m.t_end <= scenario.duration + 1e-9 for m in scenario.moves())


def test_paper_cycle_is_40_s_and_shift_is_ten_minutes_by_repetition():
    assert load_scenario("paper_cycle").duration == 40.0
    shift = load_scenario("shift_10min")
    assert shift.duration == 600.0
    assert shift.repeat is not None and shift.repeat.period * shift.repeat.count == 600.0
    assert len(shift.moves()) == shift.repeat.count * len(shift.cycle)


def test_a_minimal_scenario_loads_with_defaults(tmp_path):
    scenario = load_scenario(write(tmp_path, BASE))
    assert scenario.seed == 3
    assert scenario.start_q[0] == pytest.approx(math.radians(40.0))
    assert scenario.soil == Soil() and scenario.noise == SensorNoise(seed=3.0)
    overrides = scenario.plant_overrides()
    assert overrides["seed"] == 3.0
    assert overrides["q_init[2]"] == pytest.approx(math.radians(40.0))


def test_the_force_estimate_s_biases_may_be_negative_and_reach_the_plant(tmp_path):
    text = BASE.replace("[start]", "[noise]\nforce_bias_x = -200.0\nforce_bias_y = 50.0\n"
                        "[driver]\ndeadband = 0.02\n[start]")
    scenario = load_scenario(write(tmp_path, text))
    overrides = scenario.plant_overrides()
    assert (overrides["force_bias_x"], overrides["force_bias_y"]) == (-200.0, 50.0)
    assert scenario.driver.deadband == 0.02


def test_an_inclinometer_s_own_low_pass_reaches_the_plant_and_defaults_to_none(tmp_path):
    assert load_scenario(write(tmp_path, BASE)).plant_overrides()["inclinometer_lag"] == 0.0
    text = BASE.replace("[start]", "[noise]\ninclinometer_lag = 0.02\n[start]")
    assert load_scenario(write(tmp_path, text)).plant_overrides()["inclinometer_lag"] == 0.02


def test_the_site_s_ground_reaches_the_plant_and_defaults_to_the_machine_file_s(tmp_path):
    default = load_scenario(write(tmp_path, BASE))
    base = default.machine.base
    assert (default.ground.k_b, default.ground.c_b) == (base.k_b, base.c_b)
    text = BASE.replace("[start]", "[base]\nk_b = 3.0e7\n[start]")
    site = load_scenario(write(tmp_path, text, "site.toml")).plant_overrides()
    assert (site["k_b"], site["c_b"]) == (3.0e7, base.c_b)


def test_without_a_start_table_the_machine_s_nominal_pose_is_the_start(tmp_path):
    text = BASE.replace("[start]\nq_deg = [40.0, -100.0, -60.0]\n", "")
    scenario = load_scenario(write(tmp_path, text))
    assert scenario.start_q == scenario.machine.base.q_nominal[1:]
    assert scenario.start_payload == 0.0


def test_a_machine_path_relative_to_the_scenario(tmp_path):
    machine = (SCENARIOS_DIR.parent / "models" / "machines" / "sk135sr5.toml").read_text()
    (tmp_path / "mine.toml").write_text(machine)
    text = BASE.replace('machine = "sk135sr5"', 'machine = "mine.toml"')
    assert load_scenario(write(tmp_path, text)).machine.n == 4


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ('machine = "sk135sr5"\n', "", r"missing field 'machine' \(expected a machine name"),
        ('machine = "sk135sr5"', 'machine = "d8t"',
         r"field 'machine': no machine file 'd8t' \(expected a machine name \(sk135sr5\)"),
        ("seed = 3", "seed = 3\ncolour = 'red'", r"top level: unknown key 'colour'"),
        ("seed = 3", "seed = -3", r"field 'seed': expected an integer from 0 to 2147483646"),
        ("duration = 10.0", "duration = 0.0",
         r"field 'duration': expected a positive number, got 0.0"),
        ("duration = 10.0", "duration = 5.0",
         r"timeline\[2\]: field 't_end': expected at most the scenario duration \(5.0 s\)"),
        ("t_start = 4.0", "t_start = 2.5",
         r"timeline\[2\]: overlaps timeline\[1\]: starts at 2.5 s, before timeline\[1\] ends"
         r" at 3.0 s"),
        ("t_start = 4.0\nt_end = 6.0", "t_start = 0.5\nt_end = 0.8",
         r"timeline\[2\]: timeline out of order: starts at 0.5 s, before timeline\[1\]"),
        ("t_end = 3.0", "t_end = 1.0",
         r"timeline\[1\]: field 't_end': expected a time after t_start = 1.0 s, got 1.0 s"),
        ("q_deg = [17.2, -61.8, -35.4]", "q_deg = [17.2, -170.0, -35.4]",
         r"timeline\[1\]: field 'q_deg', joint 3 \(arm\): -170.0° is beyond the joint limits"
         r" \[-154.7°, -22.92°\]"),
        ("q_deg = [17.2, -61.8, -35.4]", "q = [0.3, -1.0, 1.5]",
         r"timeline\[1\]: field 'q', joint 4 \(bucket\): 1.5 rad is beyond the joint limits"
         r" \[-2.9 rad, 0.7 rad\]"),
        ("q_deg = [17.2, -61.8, -35.4]", "q_deg = [17.2, -61.8]",
         r"timeline\[1\]: field 'q_deg': expected a list of 3 finite numbers"),
        ("q_deg = [17.2, -61.8, -35.4]", "q_deg = [17.2, -61.8, -35.4]\nq = [0.3, -1.0, -0.6]",
         r"timeline\[1\]: expected exactly one of 'q' \(rad\) or 'q_deg' \(degrees\)"),
        ("t_end = 3.0", "t_end = 3.0\nspeed = 2.0", r"timeline\[1\]: unknown key 'speed'"),
        ("q_deg = [40.0, -100.0, -60.0]\n\n[[", "q_deg = [40.0, -100.0, -60.0]\nq = [0.7]\n\n[[",
         r"start: expected exactly one of 'q' \(rad\) or 'q_deg' \(degrees\)"),
        ("q_deg = [40.0, -100.0, -60.0]\n\n[[", "q_deg = [40.0, -100.0, 60.0]\n\n[[",
         r"start: field 'q_deg', joint 4 \(bucket\): 60.0° is beyond the joint limits"),
        ("[start]", "[soil]\ncutting = -1.0\n[start]",
         r"soil: field 'cutting': expected a number ≥ 0, got -1.0"),
        ("[start]", "[soil]\nclay = true\n[start]", r"soil: unknown key 'clay'"),
        ("[start]", "[noise]\nforce_lag = -0.01\n[start]",
         r"noise: field 'force_lag': expected a number ≥ 0, got -0.01"),
        ("[start]", "[noise]\ninclinometer_lag = -0.02\n[start]",
         r"noise: field 'inclinometer_lag': expected a number ≥ 0, got -0.02"),
        ("[start]", "[noise]\nseed = 4\n[start]", r"noise: unknown key 'seed'"),
        ("[start]", "[repeat]\nperiod = 5.0\ncount = 2\n[start]",
         r"timeline\[2\]: field 't_end': expected at most the repeat period \(5.0 s\)"),
        ("[start]", "[repeat]\nperiod = 8.0\ncount = 0\n[start]",
         r"repeat: field 'count': expected an integer from 1"),
        ("[start]", "[driver]\ngain = 'high'\n[start]",
         r"driver: field 'gain': expected a finite number, got 'high'"),
        ("[start]", "[driver]\ndeadband = -0.01\n[start]",
         r"driver: field 'deadband': expected a number ≥ 0, got -0.01"),
        ("[start]", "[soil]\nbearing = 0.0\n[start]",
         r"soil: field 'bearing': expected a positive number, got 0.0"),
        ("[start]", "[base]\nk_b = 0.0\n[start]",
         r"base: field 'k_b': expected a positive number, got 0.0"),
        ("[start]", "[base]\nc_b = -1.0\n[start]",
         r"base: field 'c_b': expected a number ≥ 0, got -1.0"),
        ("[start]", "[base]\ntrack_length = 3.0\n[start]", r"base: unknown key 'track_length'"),
    ],
)
def test_error_names_file_field_and_expectation(tmp_path, old, new, expected):
    assert old in BASE
    path = write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(str(path) + ": ")
    assert re.search(expected, message), message


def test_not_toml_and_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"case.toml: not valid TOML"):
        load_scenario(write(tmp_path, "duration = = 3"))
    with pytest.raises(ScenarioError, match=r"no such scenario file \(expected a path or one"
                       r" of: .*paper_cycle"):
        load_scenario(tmp_path / "absent.toml")


def test_a_broken_machine_file_is_reported_through_the_scenario(tmp_path):
    machine = (SCENARIOS_DIR.parent / "models" / "machines" / "sk135sr5.toml").read_text()
    (tmp_path / "broken.toml").write_text(machine.replace("m = 1050.0", "m = -1050.0"))
    path = write(tmp_path, BASE.replace('machine = "sk135sr5"', 'machine = "broken.toml"'))
    with pytest.raises(ScenarioError, match=r"case.toml: top level: field 'machine': .*broken"
                       r".toml: links\[2\] \(boom\): field 'm': expected a positive number"):
        load_scenario(path)


def test_soil_and_sensor_values_are_bounded_as_the_plant_fmu_declares_them(tmp_path):
    """The direct backend never runs a soil or a sensor the plant FMU would refuse: at each
    end of the plant's declared range (read from its variable table) a value loads and reaches
    the plant, and beyond it the scenario is refused with the file, the table and the field
    named (below 0, where the range starts at 0, the fields' own sign checks refuse it)."""
    plant = unit_model("ExcavatorPlant", load_machine())
    declared = {v.name: (v.min, v.max) for v in plant.parameters}
    fields = [("soil", key, f"soil_{key}") for key in SOIL_FIELDS]
    fields += [("noise", key, name) for key, (name, _, _) in NOISE_FIELDS.items() if key != "seed"]
    for table, key, fmu_name in fields:
        low, high = declared[fmu_name]
        ends = [(high, high * 1.5 + 1.0, "most")] + ([(low, low * 1.5 - 1.0, "least")]
                                                     if low < 0.0 else [])
        for end, beyond, bound in ends:
            text = f"[{table}]\n{key} = {end!r}\n[start]"
            path = write(tmp_path, BASE.replace("[start]", text))
            assert load_scenario(path).plant_overrides()[fmu_name] == end
            path = write(tmp_path, BASE.replace("[start]", text.replace(repr(end), repr(beyond))))
            with pytest.raises(ScenarioError, match=re.escape(
                    f"{path}: {table}: field '{key}': expected at {bound} {end:g}, got")):
                load_scenario(path)


def test_a_start_payload_is_bounded_as_the_plant_fmu_declares_it(tmp_path):
    """``start.payload`` up to the plant's declared ``payload_init`` maximum loads and reaches
    the plant; beyond it the scenario is refused (the FMU would refuse it at initialisation)."""
    plant = unit_model("ExcavatorPlant", load_machine())
    high = next(v.max for v in plant.parameters if v.name == "payload_init")
    at = write(tmp_path, BASE.replace("[start]", f"[start]\npayload = {high!r}"))
    assert load_scenario(at).plant_overrides()["payload_init"] == high
    beyond = write(tmp_path, BASE.replace("[start]", f"[start]\npayload = {2 * high!r}"))
    with pytest.raises(ScenarioError, match=re.escape(
            f"{beyond}: start: field 'payload': expected at most {high:g}, got")):
        load_scenario(beyond)


def test_the_site_s_ground_is_bounded_as_the_plant_fmu_declares_it(tmp_path):
    """``[base]``'s ``k_b`` and ``c_b`` up to the plant's declared maximum load and reach the
    plant; beyond it the scenario is refused by name (the FMU would refuse it at
    initialisation, the direct backend ran a plant that its sub-step no longer resolved). The
    maximum is the link-1-alone rule, recomputed here from the machine file's numbers."""
    machine = load_machine()
    plant = unit_model("ExcavatorPlant", machine)
    link = machine.links[0]
    omega = 2.0 * math.pi * 30.0  # link 1 alone on the ground at 30 Hz
    inertia = link.I + link.m * (link.c[0] ** 2 + link.c[1] ** 2)
    for key, rule in (("k_b", inertia * omega**2), ("c_b", 2.0 * inertia * omega)):
        high = next(v.max for v in plant.parameters if v.name == key)
        assert high == pytest.approx(rule, rel=1e-12)
        at = write(tmp_path, BASE.replace("[start]", f"[base]\n{key} = {high!r}\n[start]"))
        assert load_scenario(at).plant_overrides()[key] == high
        beyond = write(tmp_path, BASE.replace("[start]", f"[base]\n{key} = {2 * high!r}\n[start]"))
        with pytest.raises(ScenarioError, match=re.escape(
                f"{beyond}: base: field '{key}': expected at most {high:g}, got")):
            load_scenario(beyond)
