"""The study's table (harness/report/study.py): the README's paper table is what the code
renders from paper_cycle, its plant readings against hand-made records, and the one
definition of the study's values behind the report and ``main``."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.docs import rendered
from harness.report import study
from harness.runs import Run
from harness.scenario import load_scenario
from models.machine import load_machine
from tests.helpers.paper_run import paper_run


def test_readme_paper_table_is_what_the_code_renders():
    rows = study.run_study_rows(paper_run(), load_scenario(study.PAPER_SCENARIO))
    text = study.README.read_text()
    assert rendered(text, {study.README_BLOCK: study.study_markdown(rows)}) == text, (
        "run: ./dev sh python -m harness.report.study")
    by_label = {label: ours for label, ours, _ in rows}
    # the requirements on paper_cycle, read off the same table
    assert float(by_label[study.STUDY[6].label]) >= 0.6  # fill
    assert float(by_label[study.STUDY[8].label].split(" / ")[2]) >= 0.3  # bucket at the dig
    recall = by_label[study.STUDY[4].label].split(" / ")[1]
    assert recall == "1.00"  # every event of paper_cycle found


def test_rows_come_from_the_metrics_table_and_the_plant_readings():
    table = pd.DataFrame([dict(group="spectra", metric="R", signal="tau_ex1/tau1", value=0.5,
                               unit="-", description=""),
                          dict(group="spectra", metric="R_raw", signal="tau_ex1/tau1",
                               value=0.25, unit="-", description="")])
    rows = study.study_rows(table, {"relief_shares": (0.011, 0.5, 0.391)})
    labels = [r.label for r in study.STUDY]
    assert [label for label, _, _ in rows] == labels
    ours = dict((label, value) for label, value, _ in rows)
    assert ours[labels[0]] == "0.50"
    assert ours[labels[1]] == study.NOT_COMPUTED  # R_mean_removed is missing
    assert ours[labels[8]] == "0.01 / 0.50 / 0.39"
    assert [theirs for _, _, theirs in rows] == [r.study for r in study.STUDY]


def test_dump_step_by_hand():
    t = np.arange(0.0, 10.0, 0.005)
    tau = np.where(t < 5.0, 40e3, 4e3) + 1e3 * np.sin(2 * np.pi * 3.0 * t)
    events = pd.DataFrame([("ground_contact", 1.0, 2.0), ("dump", 5.0, 5.5)],
                          columns=["kind", "t_start", "t_end"])
    # the medians over 4–5 s and 5.5–6.5 s of a whole number of 3 Hz periods: the levels
    assert study.dump_steps(t, tau, events) == [pytest.approx(36e3, abs=60.0)]
    assert study.dump_steps(t, tau, events.iloc[:1]) == []


def _record(payload: np.ndarray, valves: np.ndarray) -> Run:
    machine = load_machine()
    frame = pd.DataFrame({"t": np.arange(payload.size) * 0.005, "true_payload": payload})
    for j in range(2, machine.n + 1):
        frame[f"u{j}"] = valves
    return Run(frame, pd.DataFrame(columns=["kind", "t_start", "t_end"]), machine, {})


def test_fill_and_the_full_bucket_hold_by_hand():
    payload = np.concatenate([np.zeros(100), np.linspace(0, 500, 100), np.full(300, 500.0),
                              np.zeros(100)])
    valves = np.ones(payload.size)
    valves[250:280] = 0.0   # a short hold with the full bucket
    valves[320:450] = 0.0   # the longest
    valves[520:600] = 0.0   # empty: not a full bucket
    run = _record(payload, valves)
    assert study.full_bucket_hold(run) == 320
    scenario = load_scenario(study.PAPER_SCENARIO)
    capacity = scenario.soil.density * run.machine.bucket.capacity
    assert study.fill(run, scenario) == pytest.approx(500.0 / capacity, rel=1e-12)
    assert study.full_bucket_hold(_record(np.zeros(50), np.zeros(50))) is None


def test_the_rocking_mode_is_the_site_s_when_the_scenario_sets_its_ground(tmp_path):
    """A scenario on a site twice as stiff as its machine file's (``[base]``): the report's
    nominal rocking mode is the one of a machine file whose own ground is the site's (a second
    route to the same plant), not the file's; the stiffer ground raises it."""
    from harness.simulation.direct import run_plant
    from tests.helpers.machines import write_site_scenario

    site = load_scenario(write_site_scenario(tmp_path, 2.0))
    machine = site.machine
    text = Path(machine.source).read_text()
    stiff_text = text.replace("\nk_b = 1.942e7\n", f"\nk_b = {2.0 * machine.base.k_b!r}\n")
    stiff_text = stiff_text.replace("\nc_b = 3.71e5\n", f"\nc_b = {2.0 * machine.base.c_b!r}\n")
    (tmp_path / "stiff.toml").write_text(stiff_text)
    stiff_machine = load_machine(tmp_path / "stiff.toml")
    assert stiff_machine.base.k_b == site.ground.k_b and stiff_machine.base.c_b == site.ground.c_b
    run = run_plant(dataclasses.replace(site, duration=0.05))
    on_site = study.rocking_mode(run, site)
    own = study.rocking_mode(dataclasses.replace(run, machine=stiff_machine))
    assert on_site == pytest.approx(own, rel=1e-12)
    assert on_site[0] > study.rocking_mode(run)[0] * 1.05
