"""Scenario-based acceptance runs: limits per design, pass/fail, JUnit XML.

A scenario file may carry ``[acceptance.DESIGN]`` tables; each key is a limit on one score of
that design's run on that scenario, named ``<score>_min`` or ``<score>_max`` with ``<score>`` one
of :data:`SCORES`, and each should say in a comment why it has its value. Scores marked "vs
naive" are relative to the ``naive`` design's run on the same scenario (which is run too); all
runs use the benchmark's conditioning (10/20 Hz unless asked otherwise). Example::

    [acceptance.selective_coupled]
    # every plant event shows in the command's map against the soil truth:
    event_recall_min = 1.0
    # in time: within a quarter period (0.15 s) of the 1.67 Hz rocking:
    soil_lag_max = 0.15

Configuration errors — a scenario or designs file that cannot be read, a limit on an unknown
score, a design the designs file does not have, a scenario without limits (unless asked for) —
are :class:`~harness.errors.AcceptanceError` (the command exits 2) before anything runs; a limit
that is not met, or whose score could not be computed, is a failed verdict (exit 1).
"""

from __future__ import annotations

import difflib
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from harness.designs import DEFAULT_DESIGNS, load_designs
from harness.errors import AcceptanceError
from harness.publish import mark_folder
from harness.scenario import load_scenario, scenario_path
from harness.studies.bench import (
    DEFAULT_CONDITIONING,
    FEEL_PAIR,
    NAIVE,
    SOIL_CORRELATION,
    SOIL_GAIN,
    SOIL_LAG,
    Case,
    check_designs,
    run_sweep,
)
from harness.studies.ranking import with_relative_load
from models.fmu.registry import unit_model
from models.toml_checker import FieldChecker, read_toml

#: Acceptance score names → (bench-table column, description).
SCORES = {
    "resonance_vs_naive": ("rel.resonance.band_sum.seat_alpha", "4–5 Hz content vs naive"),
    "we_rms_vs_naive": ("rel.iso2631.We_rms.seat_alpha", "W_e-weighted r.m.s. vs naive"),
    "vdv_vs_naive": ("rel.iso2631.We_vdv.seat_alpha", "W_e-weighted VDV vs naive"),
    "lumbar_fluctuation_vs_naive": ("rel.lumbar.rms_fluctuation.cockpit",
                                    "quasi-static lumbar-proxy r.m.s. fluctuation vs naive"),
    "lumbar_bio_fluctuation_vs_naive": ("rel.lumbar_bio.rms_fluctuation.cockpit",
                                        "biodynamic lumbar-proxy r.m.s. fluctuation vs naive"),
    "soil_correlation": (SOIL_CORRELATION, "correlation with the soil-caused seat motion"),
    "soil_lag": (SOIL_LAG, "lag behind the soil-caused seat motion (s)"),
    "soil_gain": (SOIL_GAIN, "gain on the soil-caused seat motion"),
    "event_recall": (f"similarity.recall.{FEEL_PAIR}",
                     "similarity-map event recall (command vs soil truth)"),
    "event_precision": (f"similarity.precision.{FEEL_PAIR}",
                        "similarity-map event precision (command vs soil truth)"),
    "event_f1": (f"similarity.f1.{FEEL_PAIR}", "similarity-map event F1 (command vs soil truth)"),
    "feel_kept": ("feel_kept", "feel kept (bench ranking)"),
    "load_removed": ("load_removed", "load removed (bench ranking)"),
}
#: Scores that need the plant's soil truth.
SOIL_SCORES = {"soil_correlation", "soil_lag", "soil_gain", "event_recall", "event_precision",
               "event_f1", "feel_kept"}


@dataclass(frozen=True)
class Limit:
    """``score`` of ``design`` on ``scenario`` (a name or a path) bounded by ``value``."""

    scenario: str
    design: str
    score: str
    bound: str  # "min" or "max"
    value: float

    @property
    def scenario_name(self) -> str:
        return Path(self.scenario).stem

    @property
    def column(self) -> str:
        return SCORES[self.score][0]

    def check(self, measured: float) -> bool:
        if not math.isfinite(measured):
            return False
        return measured >= self.value if self.bound == "min" else measured <= self.value


@dataclass(frozen=True)
class Verdict:
    limit: Limit
    measured: float
    passed: bool
    error: str = ""


@dataclass(frozen=True)
class Acceptance:
    """What an acceptance run checked, and the scenarios it found no limits in."""

    verdicts: list[Verdict]
    without_limits: list[str] = field(default_factory=list)


def _limit_hint(key: str) -> str:
    """`` (did you mean 'x'?)`` with the limit names nearest ``key`` (both bounds of a score
    given without one); empty when none is near."""
    if key in SCORES:
        return f" (did you mean '{key}_min' or '{key}_max'?)"
    names = [f"{score}_{bound}" for score in SCORES for bound in ("min", "max")]
    close = difflib.get_close_matches(key, names, n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def acceptance_limits(scenario: str) -> list[Limit]:
    """The limits a scenario file carries (none if it has no ``[acceptance]`` table)."""
    path = scenario_path(scenario)
    data = read_toml(path, AcceptanceError, "scenario")
    check = FieldChecker(str(path), AcceptanceError)
    tables = data.get("acceptance", {})
    if not isinstance(tables, dict):
        raise AcceptanceError(f"{path}: 'acceptance': expected [acceptance.DESIGN] tables")
    limits = []
    for design, table in tables.items():
        if not isinstance(table, dict):
            raise AcceptanceError(f"{path}: acceptance.{design}: expected a table")
        for key, value in table.items():
            score, _, bound = key.rpartition("_")
            if bound not in ("min", "max") or score not in SCORES:
                raise AcceptanceError(
                    f"{path}: acceptance.{design}: unknown limit '{key}'{_limit_hint(key)};"
                    " expected"
                    f" SCORE_min or SCORE_max with SCORE one of {', '.join(SCORES)}")
            value = check.number(table, key, f"acceptance.{design}")
            limits.append(Limit(str(scenario), design, score, bound, value))
    return limits


def checked_limits(scenarios: list[str], designs_file: str | Path = DEFAULT_DESIGNS,
                   allow_no_limits: bool = False) -> Acceptance:
    """Every scenario's limits with their designs checked against the designs file, before
    anything runs (module notes); verdicts empty."""
    limits: list[Limit] = []
    without = []
    for name in scenarios:
        mine = acceptance_limits(name)
        if not mine:
            if not allow_no_limits:
                raise AcceptanceError(
                    f"{scenario_path(name)}: no [acceptance.DESIGN] limits to check (add"
                    " some, or pass --allow-no-limits to skip scenarios without them)")
            without.append(name)
            continue
        scenario = load_scenario(name)
        designs = load_designs(unit_model("SalientSeat", scenario.machine), designs_file)
        if NAIVE not in designs:
            raise AcceptanceError(f"{designs_file}: needs a '{NAIVE}' design (the reference"
                                  " of every 'vs naive' score)")
        for design in dict.fromkeys(lim.design for lim in mine):
            if design not in designs:
                close = difflib.get_close_matches(design, list(designs), n=1)
                hint = f"did you mean '{close[0]}'? " if close else ""
                raise AcceptanceError(
                    f"{scenario_path(name)}: [acceptance.{design}]: no design named"
                    f" '{design}' in {designs_file} ({hint}have: {', '.join(designs)})")
        limits += mine
    return Acceptance([Verdict(lim, math.nan, False) for lim in limits], without)


def _not_computed(limit: Limit, row: pd.Series) -> str:
    if limit.score in SOIL_SCORES and not row.get("soil_truth", 1.0):
        return ("not computed: the run has no true_ddq1_soil that varies (a plant without the"
                " counterfactual twin, or a run whose bucket never touched soil)")
    if limit.score in SOIL_SCORES:
        return "not computed: the command does not vary (a design that commands nothing)"
    return "not computed for this run"


def evaluate(limits: list[Limit], table: pd.DataFrame) -> list[Verdict]:
    """Check each limit against its case in a bench table (with naive on the same scenario)."""
    scored = with_relative_load(table) if (table["status"] == "ok").any() else table
    verdicts = []
    for limit in limits:
        row = table[(table["scenario"] == limit.scenario) & (table["design"] == limit.design)]
        if row.empty:
            verdicts.append(Verdict(limit, math.nan, False, "case missing"))
            continue
        if row.iloc[0]["status"] != "ok":
            first = row.iloc[0]
            verdicts.append(Verdict(limit, math.nan, False,
                                    f"case {first['status']}: {first['error']}"))
            continue
        hit = scored[(scored["scenario"] == limit.scenario) & (scored["design"] == limit.design)]
        measured = float(hit.iloc[0][limit.column]) if limit.column in hit else math.nan
        error = "" if math.isfinite(measured) else _not_computed(limit, hit.iloc[0])
        verdicts.append(Verdict(limit, measured, limit.check(measured), error))
    return verdicts


def acceptance_cases(limits: list[Limit], conditioning: tuple[float, float]
                     = DEFAULT_CONDITIONING) -> list[Case]:
    pairs = {(lim.scenario, lim.design) for lim in limits}
    pairs |= {(scenario, NAIVE) for scenario, _ in pairs}
    return [Case(scenario, design, conditioning=conditioning)
            for scenario, design in sorted(pairs)]


def check_accept_designs(limits: list[Limit], designs_file: str | Path,
                         conditioning: tuple[float, float]) -> None:
    """Every design the limits name, and ``naive`` (the load reference), checked on every
    scenario's machine at the run's conditioning before anything runs: a design that cannot
    run is a configuration error, not a failed limit."""
    scenarios = {lim.scenario: load_scenario(lim.scenario) for lim in limits}
    names = [NAIVE, *dict.fromkeys(lim.design for lim in limits)]
    check_designs(scenarios, designs_file, names, [conditioning])


def run_acceptance(scenarios: list[str], out_dir: str | Path,
                   designs_file: str | Path = DEFAULT_DESIGNS,
                   workers: int | None = None,
                   conditioning: tuple[float, float] = DEFAULT_CONDITIONING,
                   allow_no_limits: bool = False) -> Acceptance:
    """Check the configuration, run every case the limits need into ``out_dir/cases`` (the
    folder marked as accept's, :func:`harness.publish.mark_folder`), and judge each limit."""
    checked = checked_limits(scenarios, designs_file, allow_no_limits)
    limits = [v.limit for v in checked.verdicts]
    if not limits:
        return checked
    check_accept_designs(limits, designs_file, conditioning)
    mark_folder(Path(out_dir), "accept")
    table = run_sweep(acceptance_cases(limits, conditioning), out_dir, designs_file, workers)
    return Acceptance(evaluate(limits, table), checked.without_limits)


def junit_xml(verdicts: list[Verdict], skipped: Iterable[str] = ()) -> bytes:
    """JUnit XML: a test suite per scenario, a test case per design and limit; a scenario of
    ``skipped`` (no limits, ``--allow-no-limits``) a suite with one skipped case, so a CI job
    finds the file and sees what was not checked."""
    root = ET.Element("testsuites", name="salient-seat acceptance")
    for scenario in skipped:
        name = Path(scenario).stem
        suite = ET.SubElement(root, "testsuite", name=name, tests="1", failures="0",
                              errors="0", skipped="1")
        case = ET.SubElement(suite, "testcase", classname=name, name="acceptance limits")
        ET.SubElement(case, "skipped", message="no [acceptance.DESIGN] limits"
                      " (--allow-no-limits)")
    for scenario in dict.fromkeys(v.limit.scenario for v in verdicts):
        mine = [v for v in verdicts if v.limit.scenario == scenario]
        name = mine[0].limit.scenario_name
        suite = ET.SubElement(root, "testsuite", name=name, tests=str(len(mine)),
                              failures=str(sum(not v.passed for v in mine)), errors="0")
        for v in mine:
            lim = v.limit
            case = ET.SubElement(suite, "testcase", classname=f"{name}.{lim.design}",
                                 name=f"{lim.score}_{lim.bound}")
            if not v.passed:
                text = (v.error or f"{lim.score} = {v.measured:.4g}, limit {lim.bound}"
                        f" {lim.value:g} ({SCORES[lim.score][1]})")
                ET.SubElement(case, "failure", message=text, type="AcceptanceLimit").text = text
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)
