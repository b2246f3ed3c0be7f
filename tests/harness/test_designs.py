"""Designs files and parameter overrides: the shipped designs are valid for any number of links
and mean what their names say; a design is checked when used; every parameter a user gives is
checked the same way (names, integers, Booleans, ranges, ordered pairs)."""

from __future__ import annotations

import re

import pytest

from harness.designs import (
    DesignError,
    check_parameters,
    load_designs,
    parse_overrides,
    select_design,
)
from models.fmu.registry import unit_model
from models.fmu.step_model import order_violations
from models.machine import load_machine
from models.mechanics.decomposition import source_names
from tests.helpers.machines import write_machine


@pytest.fixture(scope="module")
def unit():
    return unit_model("SalientSeat", load_machine())


@pytest.fixture(scope="module", params=[2, 3, 4, 5])
def unit_n(request, tmp_path_factory):
    machine = load_machine(write_machine(tmp_path_factory.mktemp("m"), request.param))
    return request.param, unit_model("SalientSeat", machine)


def weights(unit, parameters) -> dict[str, float]:
    p = unit.parameter_vector(parameters)
    index = {v.name: i for i, v in enumerate(unit.parameters)}
    return {v.name: p[index[v.name]] for v in unit.parameters if v.name.startswith("w_")}


def test_shipped_designs(unit):
    designs = load_designs(unit)
    required = {"naive", "bandstop_4_5", "lowpass_3", "selective_ext", "selective_all"}
    assert required <= set(designs)
    assert len(designs) >= len(required) + 2
    assert designs["naive"].parameters["source_mode"] == 1
    assert designs["bandstop_4_5"].parameters["bandstop"] == 1
    ext = weights(unit, designs["selective_ext"].parameters)
    assert ext["w_ext"] == 1 and sum(ext.values()) == 1


def test_every_shipped_design_works_for_2_to_5_links(unit_n):
    n, unit = unit_n
    designs = load_designs(unit)
    for design in designs.values():
        assert design.parameters  # checked against this machine's unit without an error
    every = weights(unit, designs["selective_all"].parameters)
    # 3n + 1 sources (models/README.md §4), every one of them weighted 1
    assert len(every) == len(source_names(n)) == 3 * n + 1
    assert all(w == 1 for w in every.values())
    boom = weights(unit, designs["selective_ext_boom"].parameters)
    assert {k for k, w in boom.items() if w} == {"w_ext", "w_acc[2]"}


def test_a_family_sets_every_link_and_an_index_wins(unit):
    out = check_parameters(unit, {"w_vel": 0.5, "w_vel[3]": 2.0}, "d.toml", "design 'x'")
    assert out == {"w_vel[1]": 0.5, "w_vel[2]": 0.5, "w_vel[3]": 2.0, "w_vel[4]": 0.5}


def test_a_design_is_checked_only_when_used(unit, tmp_path):
    path = tmp_path / "d.toml"
    path.write_text('[designs.good]\nw_ext = 1.0\n[designs.four]\n"w_acc[4]" = 1.0\n'
                    "[designs.bad]\nwashout_hz = -1.0\n")
    three = unit_model("SalientSeat", load_machine(write_machine(tmp_path, 3)))
    designs = load_designs(three, path)
    assert designs["good"].parameters == {"w_ext": 1.0}
    with pytest.raises(DesignError, match=r"d\.toml: design 'four': unknown parameter"
                       r" 'w_acc\[4\]': this machine has w_acc\[1\] … w_acc\[3\]"):
        designs["four"].parameters  # noqa: B018
    assert load_designs(unit, path)["four"].parameters == {"w_acc[4]": 1.0}
    with pytest.raises(DesignError, match=r"design 'bad': field 'washout_hz': expected a number"
                       r" in \[0, 20\], got -1\.0"):
        select_design(unit, "bad", path)


def test_unknown_names(unit, tmp_path):
    path = tmp_path / "d.toml"
    path.write_text('[designs.mine]\nw_ext = 1.0\n"w_accel[2]" = 0.5\n')
    with pytest.raises(DesignError, match=r"d\.toml: design 'mine': unknown parameter"
                       r" 'w_accel\[2\]' \(did you mean w_acc\[2\]"):
        load_designs(unit, path)["mine"].parameters  # noqa: B018
    with pytest.raises(DesignError, match=r"no design named 'mien' \(did you mean 'mine'\?"
                       r" have: mine\)"):
        select_design(unit, "mien", path)


def test_values_of_the_wrong_kind(unit, tmp_path):
    path = tmp_path / "d.toml"
    path.write_text("[designs.fast]\nwashout_hz = 'soft'\n[designs.half]\nsource_mode = 0.5\n"
                    "[designs.flag]\nbandstop = 2\n")
    designs = load_designs(unit, path)
    with pytest.raises(DesignError, match="field 'washout_hz': expected a finite number, got"
                       " 'soft'"):
        designs["fast"].parameters  # noqa: B018
    with pytest.raises(DesignError, match=r"field 'source_mode': expected an integer, got 0\.5"):
        designs["half"].parameters  # noqa: B018
    with pytest.raises(DesignError, match=r"field 'bandstop': expected true or false \(or 1/0\)"):
        designs["flag"].parameters  # noqa: B018


def test_set_overrides(unit):
    assert parse_overrides(unit, ["cond_pass_hz=10", "cond_stop_hz=20"]) == {
        "cond_pass_hz": 10.0, "cond_stop_hz": 20.0}
    assert parse_overrides(unit, ["bandstop=true", "source_mode=1"]) == {
        "bandstop": 1.0, "source_mode": 1.0}
    with pytest.raises(DesignError, match="expected NAME=VALUE"):
        parse_overrides(unit, ["cond_pass_hz"])
    with pytest.raises(DesignError, match="unknown parameter 'cond_pass'"):
        parse_overrides(unit, ["cond_pass=3"])
    with pytest.raises(DesignError, match=r"--set: override: field 'source_mode': expected"
                       r" an integer, got 0\.5"):
        parse_overrides(unit, ["source_mode=0.5"])
    with pytest.raises(DesignError, match="'bandstop': expected true or false"):
        parse_overrides(unit, ["bandstop=0.5"])
    with pytest.raises(DesignError, match="--set coupled=yes: expected a number, or true or"
                       " false, got 'yes'"):
        parse_overrides(unit, ["coupled=yes"])


@pytest.mark.parametrize(("items", "base", "expected"), [
    (["cond_pass_hz=5", "cond_stop_hz=2"], None,
     "'cond_pass_hz' = 5 must be below 'cond_stop_hz' = 2"),
    (["cond_pass_hz=5"], None, "'cond_pass_hz' = 5 must be below 'cond_stop_hz' = 3"),
    (["cond_stop_hz=10"], {"cond_pass_hz": 20.0, "cond_stop_hz": 40.0},
     "'cond_pass_hz' = 20 must be below 'cond_stop_hz' = 10"),
    (["bandstop_low_hz=6"], None, "'bandstop_low_hz' = 6 must be below 'bandstop_high_hz' = 5"),
    (["q_min[2]=1.5"], None, r"'q_min\[2\]' = 1.5 must be below 'q_max\[2\]' = 1.2"),
    (["identify_cond_pass_hz=30"], None,
     "'identify_cond_pass_hz' = 30 must be below 'identify_cond_stop_hz' = 20"),
    (["identify_highpass_hz=4"], None,
     "'identify_highpass_hz' = 4 must be below 'identify_lowpass_hz' = 3"),
    (["c_b_min=3e6", "c_b_max=2e6"], None,
     r"'c_b_min' = 3e\+06 must be at most 'c_b_max' = 2e\+06"),
])
def test_ordered_pairs_are_refused_on_the_values_the_unit_would_run_with(unit, items, base,
                                                                         expected):
    with pytest.raises(DesignError, match=expected):
        parse_overrides(unit, items, base)


def test_every_pair_the_fmu_refuses_is_refused_here(unit_n):
    """The FMU refuses an unordered pair at initialisation (``StepModel.ordered``; its C check
    is tested in tests/fmu_src/test_fmu_checks.py); a command refuses the same values before
    any run, on every machine size, so the direct backend never runs what the FMU would refuse.
    Each name in turn is set to its partner's default (equal is not below), or for bounds that
    may coincide beyond it (and at it, which passes); the default itself passes."""
    n, unit = unit_n
    defaults = {v.name: float(v.start) for v in unit.parameters}
    # two filters' edges, the identification's band, the band-stop, the identified ground's
    # two pairs of bounds, a range per link
    assert len(unit.ordered) == 6 + n
    assert sum(pair.equal for pair in unit.ordered) == 2
    for low, high, equal in unit.ordered:
        margin = (lambda v: abs(v) * 0.5 + 1.0) if equal else (lambda v: 0.0)
        for name, value in ((low, defaults[high] + margin(defaults[high])),
                            (high, defaults[low] - margin(defaults[low]))):
            assert order_violations(unit, {name: value})
            with pytest.raises(DesignError, match=re.escape(f"'{low}' = ")):
                parse_overrides(unit, [f"{name}={value!r}"])
        if equal:
            assert not order_violations(unit, {low: defaults[high]})
        assert parse_overrides(unit, [f"{low}={defaults[low]!r}"]) == {low: defaults[low]}
