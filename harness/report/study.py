"""The study's numbers beside a run's: the one table of them (harness/README.md, Scores).

:data:`STUDY` names every reading set beside the study ("Extraction of salient seat motion
from excavator joint torques by the partial Lagrangian method and motion propagation forces")
and holds the study's own values, once. The run report's "Against the study" table,
``salient-seat main``'s headline and the README's paper table are :func:`study_rows` of it.

A reading is either rows of the run's ``metrics.csv`` (``group, metric, signal``; several are
shown joined by " / ") or a *plant reading* of :func:`plant_readings`, read from the plant's
truth columns of the run and from the plant linearised by ``models.plant.model.plant_modes``:

* ``fill``: the payload at its largest over the soil's density times the bucket's capacity;
* ``dig_force``: the largest soil force on the bucket, ``|true_F_soil|`` (kN), the dig peak;
* ``relief_shares``: each actuated joint's applied torque ``|true_tau_j|`` at the dig peak over
  its relief torque (boom, arm, bucket on an excavator);
* ``dump_step``: per dump event, the median of the paper-band ``tau_ex1`` over the second
  before the dump less its median over the second after it (kN·m; the largest if several);
* ``rocking_nominal``: frequency (Hz) and damping ratio of the plant's lowest mode at rest at
  its nominal pose, valves closed, no soil, on the scenario's ground under the tracks;
* ``rocking_loaded``: the same at the pose and payload where the operator holds the full
  bucket: the start of the longest stretch of closed valves with the payload at 99 % of its
  largest.

What a run cannot give (a recorded log has no plant truth; a run without its scenario file
no soil density) is left out and shown as "not computed".

``python -m harness.report.study`` rewrites the README's paper table (the block between
``<!-- begin paper-table -->`` and ``<!-- end paper-table -->``) from ``paper_cycle`` with the
study's design, run through the direct backend (equal to ``./dev main``'s run through the
FMUs to 1e-9); a test checks that the committed table is what it renders.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from harness.runs import META, Run
from harness.scenario import Scenario, load_scenario, recorded_scenario
from harness.scores.metrics import Analysed

Row = tuple[str, str, str]
#: The columns of the study's table (the report's ``study.csv``).
STUDY_COLUMNS = ("score", "this run", "study")
NOT_COMPUTED = "not computed"
#: The dump step is read over this long before and after the dump (s).
DUMP_WINDOW_S = 1.0
#: The payload counts as the full bucket's from this share of its largest value.
FULL_BUCKET = 0.99
#: The README with the paper table, its block's name, and the run it shows.
README = Path(__file__).resolve().parents[2] / "README.md"
README_BLOCK = "paper-table"
PAPER_SCENARIO = "paper_cycle"
PAPER_DESIGN = "selective_ext"


@dataclass(frozen=True)
class Reading:
    """One line of the table: what it is, where its value comes from, the study's value."""

    label: str
    rows: tuple[Row, ...] = ()
    plant: str = ""
    study: str = ""
    fmt: str = ".2f"


_SIM_TAU = "tau_ex1~alpha_machine"
_SIM_FEEL = "true_ddq1_soil~seat_alpha"


def _prf(pair: str) -> tuple[Row, ...]:
    return tuple(("similarity", m, pair) for m in ("precision", "recall", "f1"))


#: The readings beside the study, in the order every table shows them (module notes).
STUDY = (
    Reading("R over 0–6 Hz (tau_ex1 vs tau1; single-sided amplitude, DC kept: `R`)",
            (("spectra", "R", "tau_ex1/tau1"),), study="0.72"),
    Reading("R, both mean-removed / plain FFT magnitude, DC kept (`R_mean_removed` / `R_raw`)",
            (("spectra", "R_mean_removed", "tau_ex1/tau1"), ("spectra", "R_raw", "tau_ex1/tau1"))),
    Reading("ratio over 2–3 Hz (detrended, Hann-windowed: `R_band`)",
            (("spectra", "R_band", "tau_ex1/tau1"),), study="≈ 0.70", fmt=".2g"),
    Reading("tau1 with its 4–5 Hz bins removed vs tau1 (`R_resonance_removed`)",
            (("spectra", "R_resonance_removed", "tau1"),), study="0.99"),
    Reading("similarity, tau_ex1 vs the machine's seat acceleration: precision / recall / F1"
            " against every plant event", _prf(_SIM_TAU),
            study="events found at contact and dumping"),
    Reading("similarity, the soil-caused seat acceleration vs the seat command: precision /"
            " recall / F1", _prf(_SIM_FEEL)),
    Reading("bucket fill at its fullest, share of its capacity", plant="fill"),
    Reading("dig peak: the soil's force on the bucket (kN)", plant="dig_force", fmt=".1f"),
    Reading("dig peak: boom / arm / bucket torque as a share of relief", plant="relief_shares"),
    Reading("dump: step in the paper-band tau_ex1 (kN·m)", plant="dump_step", fmt=".1f"),
    Reading("rocking mode at the nominal pose: frequency (Hz) / damping ratio",
            plant="rocking_nominal", fmt=".3g"),
    Reading("rocking mode holding the full bucket: frequency (Hz) / damping ratio",
            plant="rocking_loaded", fmt=".3g"),
)


def _has(run: Run, *columns: str) -> bool:
    return set(columns) <= set(run.signals.columns)


def fill(run: Run, scenario: Scenario) -> float:
    """The payload at its largest over the soil's density times the bucket's capacity."""
    capacity = scenario.soil.density * run.machine.bucket.capacity
    return float(run.signals["true_payload"].max()) / capacity


def dig_peak(run: Run) -> int:
    """The sample of the largest soil force on the bucket."""
    force = np.hypot(run.signals["true_F_soil_x"], run.signals["true_F_soil_y"])
    return int(np.argmax(force.to_numpy()))


def relief_shares(run: Run) -> tuple[float, ...]:
    """Each actuated joint's applied torque at the dig peak over its relief torque."""
    from models.plant.hydraulics import actuators

    k = dig_peak(run)
    torque = np.array([run.signals[f"true_tau{j}"].iloc[k] for j in range(2, run.machine.n + 1)])
    return tuple(float(v) for v in np.abs(torque) / np.array(actuators(run.machine).relief_torque))


def dump_steps(t: np.ndarray, tau_ex1: np.ndarray, events: pd.DataFrame) -> list[float]:
    """Per dump event, the median of ``tau_ex1`` over the second before it less its median
    over the second after it."""
    steps = []
    for event in events[events["kind"] == "dump"].itertuples():
        before = tau_ex1[(t >= event.t_start - DUMP_WINDOW_S) & (t < event.t_start)]
        after = tau_ex1[(t > event.t_end) & (t <= event.t_end + DUMP_WINDOW_S)]
        if before.size and after.size:
            steps.append(float(np.median(before) - np.median(after)))
    return steps


def full_bucket_hold(run: Run) -> int | None:
    """The first sample of the longest stretch of closed valves with a full bucket."""
    s = run.signals
    valves = [f"u{j}" for j in range(2, run.machine.n + 1)]
    payload = s["true_payload"].to_numpy()
    held = (s[valves].to_numpy() == 0.0).all(axis=1) & (payload >= FULL_BUCKET * payload.max())
    if not held.any() or payload.max() <= 0.0:
        return None
    edges = np.flatnonzero(np.diff(np.concatenate([[0], held.astype(int), [0]])))
    starts, ends = edges[::2], edges[1::2]
    return int(starts[np.argmax(ends - starts)])


def rocking_mode(run: Run, scenario: Scenario | None = None, at: int | None = None
                 ) -> tuple[float, float]:
    """Frequency (Hz) and damping ratio of the plant's lowest mode: at its nominal pose (on the
    scenario's ground under the tracks, if ``scenario`` is given), or (``scenario`` and sample
    ``at`` given) at that sample's pose and payload."""
    from models.plant.model import plant_model, plant_modes

    machine = run.machine
    p = None
    if scenario is not None:
        values = asdict(scenario.ground)
        if at is not None:
            s = run.signals
            values = scenario.plant_overrides() | {
                f"q_init[{j}]": float(s[f"true_q{j}"].iloc[at]) for j in range(2, machine.n + 1)
            } | {"payload_init": float(s["true_payload"].iloc[at])}
        p = plant_model(machine).parameter_vector(values)
    mode = min(plant_modes(machine, p), key=lambda m: m.frequency_hz)
    return mode.frequency_hz, mode.damping_ratio


def _scenario(run: Run) -> Scenario | None:
    """The scenario the run recorded, on the run's machine; for a run from before the record,
    its scenario file as it is now."""
    source = str(run.directory / META) if run.directory else "<run>"
    recorded = recorded_scenario(run.meta, run.machine, source)
    if recorded is not None:
        return recorded
    path = run.meta.get("scenario_file")
    if not path or not Path(str(path)).is_file():
        return None
    return load_scenario(str(path), run.machine)


def plant_readings(run: Run, analysed: Analysed, scenario: Scenario | None = None
                   ) -> dict[str, tuple[float, ...]]:
    """The plant readings of a run (module notes) that it can give, by name; ``scenario``
    defaults to the run's own scenario file."""
    scenario = scenario or _scenario(run)
    out: dict[str, tuple[float, ...]] = {}
    readers: dict[str, tuple[tuple[str, ...], Callable[[], tuple[float, ...] | None]]] = {
        "fill": (("true_payload",),
                 lambda: (fill(run, scenario),) if scenario is not None else None),
        "dig_force": (("true_F_soil_x", "true_F_soil_y"), lambda: (float(np.hypot(
            run.signals["true_F_soil_x"], run.signals["true_F_soil_y"]).max()) / 1e3,)),
        "relief_shares": (("true_F_soil_x", "true_F_soil_y",
                           *[f"true_tau{j}" for j in range(2, run.machine.n + 1)]),
                          lambda: relief_shares(run)),
        "dump_step": ((), lambda: _largest(dump_steps(analysed.t, analysed.tau_ex1, run.events))
                      if analysed.tau_ex1 is not None else None),
        "rocking_nominal": (("true_q1",), lambda: rocking_mode(run, scenario)),
        "rocking_loaded": (("true_payload", *[f"u{j}" for j in range(2, run.machine.n + 1)]),
                           lambda: _loaded_mode(run, scenario)),
    }
    for name, (columns, read) in readers.items():
        if _has(run, *columns):
            value = read()
            if value is not None:
                out[name] = value
    return out


def _largest(steps: list[float]) -> tuple[float] | None:
    return (max(steps, key=abs) / 1e3,) if steps else None


def _loaded_mode(run: Run, scenario: Scenario | None) -> tuple[float, float] | None:
    at = full_bucket_hold(run)
    if scenario is None or at is None:
        return None
    return rocking_mode(run, scenario, at)


def _metric(table: pd.DataFrame, row: Row) -> float:
    group, metric, signal = row
    hit = table[(table["group"] == group) & (table["metric"] == metric)
                & (table["signal"] == signal)]
    return float(hit["value"].iloc[0]) if len(hit) else float("nan")


def reading_values(reading: Reading, table: pd.DataFrame,
                   plant: dict[str, tuple[float, ...]]) -> tuple[float, ...]:
    """A reading's values from a metrics table and the plant readings (NaN where missing)."""
    if reading.plant:
        return plant.get(reading.plant, (float("nan"),))
    return tuple(_metric(table, row) for row in reading.rows)


def formatted(reading: Reading, values: tuple[float, ...]) -> str:
    """The values as the tables print them, " / "-joined; "not computed" if any is missing."""
    if not values or not all(np.isfinite(v) for v in values):
        return NOT_COMPUTED
    return " / ".join(format(v, reading.fmt) for v in values)


def study_rows(table: pd.DataFrame, plant: dict[str, tuple[float, ...]]
               ) -> list[tuple[str, str, str]]:
    """``(label, this run, the study)`` for every reading of :data:`STUDY`."""
    return [(r.label, formatted(r, reading_values(r, table, plant)), r.study) for r in STUDY]


def study_markdown(rows: list[tuple[str, str, str]]) -> str:
    """The study's table as Markdown."""
    from harness.publish import markdown_table

    return markdown_table(list(STUDY_COLUMNS), [list(r) for r in rows])


def paper_cycle_run() -> tuple[Run, Scenario]:
    """``paper_cycle`` with the study's design through the direct backend, and its scenario."""
    from harness.designs import select_design
    from harness.simulation.direct import run_direct
    from models.fmu.registry import unit_model

    scenario = load_scenario(PAPER_SCENARIO)
    design = select_design(unit_model("SalientSeat", scenario.machine), PAPER_DESIGN)
    return run_direct(scenario, design.parameters), scenario


def run_study_rows(run: Run, scenario: Scenario | None = None) -> list[tuple[str, str, str]]:
    """:func:`study_rows` of a run, scored here."""
    from harness.scores.metrics import score_run

    scores = score_run(run)
    return study_rows(scores.table, plant_readings(run, scores.analysed, scenario))


def main() -> int:
    from harness.docs import rendered

    run, scenario = paper_cycle_run()
    table = study_markdown(run_study_rows(run, scenario))
    README.write_text(rendered(README.read_text(), {README_BLOCK: table}))
    print(f"updated {README}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
