"""Design benchmarks: scenario × design × variation cases at one conditioning, run in parallel,
resumable (harness/README.md, Benchmarks).

A :class:`Case` names a scenario, a design, a *variation* of the scenario's parameters
(``seed``, ``soil.<field>``, ``noise.<field>``) and the benchmark's *conditioning*: every
design runs with the same online ``cond_pass_hz``/``cond_stop_hz`` (default 10/20 Hz; the
paper's 1/3 Hz is a second setting), whatever its own table says, so a low-pass is never
mistaken for a selection; a design that wants its own smoothing says so with its post-filter
parameters. :func:`case_row` runs one case (co-simulation + scores) and returns one flat row;
:func:`run_sweep` runs many on a local process pool or a Dask cluster, writes each finished
case atomically to ``OUT/cases/<key>.json`` (its row) and ``OUT/cases/<key>.parquet`` (the
seat command and the soil truth, for the report's figures) with the digest of what the case
ran from (:func:`case_inputs_digest`: the scenario as varied, its machine included, the
design's table and the code), and skips the cases already finished there from the same
inputs, so an interrupted sweep resumes where it stopped and a case whose design, scenario,
machine or code changed since is run again (``executor="inline"`` runs the cases
one after the other in the calling process, for debugging and small sweeps). A case that
raises is recorded with
``status = "failed"`` and its error; a case that kills its worker process is retried alone
and, if it kills that one too, recorded as ``"crashed"``; the sweep goes on either way.

A variation is checked by the scenario file's own checker (:func:`varied_scenario`), so a seed
or a soil value that a scenario file refuses is refused here with the same message.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import time
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness.designs import (
    DEFAULT_DESIGNS,
    Design,
    check_parameters,
    load_designs,
    unknown_design,
)
from harness.errors import ScenarioError, SweepError, UserError
from harness.publish import write_atomic
from harness.runs import Run
from harness.scenario import BASE_FIELDS, Scenario, scenario_from_dict, scenario_path
from harness.scores.metrics import SOIL_TRUTH, score_run
from harness.signals import write_table
from harness.simulation.runner import plant_note, run_scenario
from models.conditioning.sizing import BENCH_CONDITIONING
from models.fmu.build import FMU_SRC
from models.fmu.registry import unit_model
from models.fmu.step_model import StepModel
from models.plant.model import STATUS_STATE_HELD
from models.plant.sensors import NOISE_FIELDS
from models.plant.soil import SOIL_FIELDS
from models.toml_checker import read_toml

NAIVE = "naive"
#: The benchmark's default online conditioning and the paper's (pass, stop) edges, Hz.
DEFAULT_CONDITIONING = BENCH_CONDITIONING
#: The design's command and the soil truth it is judged against (harness/README.md, Benchmarks).
COMMAND = "seat_alpha"
FEEL_PAIR = f"{SOIL_TRUTH}~{COMMAND}"
#: Feel of the command against the soil truth: correlation, lag, gain, anti-phase (ranked through
#: :func:`harness.scores.feel.feel_kept`), and the similarity map's events.
SOIL_CORRELATION = f"feel.soil_correlation.{COMMAND}"
SOIL_LAG = f"feel.soil_lag.{COMMAND}"
SOIL_GAIN = f"feel.soil_gain.{COMMAND}"
SOIL_ANTIPHASE = f"feel.soil_antiphase.{COMMAND}"
FEEL_SCORES = (
    SOIL_CORRELATION, SOIL_LAG, SOIL_GAIN, SOIL_ANTIPHASE,
    f"similarity.precision.{FEEL_PAIR}", f"similarity.recall.{FEEL_PAIR}",
    f"similarity.f1.{FEEL_PAIR}",
)
#: Load the command puts on the operator in the remote cockpit (lower is better), each
#: relative to ``naive`` on the same case.
LOAD_SCORES = (
    f"resonance.band_sum.{COMMAND}",
    f"iso2631.We_rms.{COMMAND}",
    f"iso2631.We_vdv.{COMMAND}",
    "lumbar.rms_fluctuation.cockpit",
    "lumbar_bio.rms_fluctuation.cockpit",
)
#: Signal columns kept per case for the report's figures.
TRACE_COLUMNS = ("t", COMMAND, SOIL_TRUTH)
#: The key a worker returns the traces under (taken out of the row before it is written).
TRACES = "_traces"

Value = int | float
Variation = tuple[tuple[str, Value], ...]


@dataclass(frozen=True)
class Case:
    """One benchmark case."""

    scenario: str
    design: str
    variation: Variation = ()
    backend: str = "direct"
    conditioning: tuple[float, float] = DEFAULT_CONDITIONING

    @property
    def key(self) -> str:
        text = json.dumps([self.scenario, self.design, sorted(self.variation), self.backend,
                           list(self.conditioning)])
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def label(self) -> str:
        varied = ",".join(f"{k}={v:g}" for k, v in self.variation)
        return f"{self.scenario}/{self.design}" + (f"[{varied}]" if varied else "")

    def identity(self) -> dict[str, Any]:
        """The columns that name this case in the table."""
        return {"key": self.key, "scenario": self.scenario, "design": self.design,
                "backend": self.backend, "conditioning": conditioning_label(self.conditioning),
                "cond_pass_hz": self.conditioning[0], "cond_stop_hz": self.conditioning[1],
                **{f"var.{k}": v for k, v in self.variation}}


def conditioning_label(edges: tuple[float, float]) -> str:
    """``10:20 Hz`` for edges (10, 20)."""
    return f"{edges[0]:g}:{edges[1]:g} Hz"


def variation_keys() -> list[str]:
    """Every parameter a variation may set."""
    noise = [f"noise.{k}" for k in NOISE_FIELDS if k != "seed"]
    return ["seed", *[f"soil.{k}" for k in SOIL_FIELDS], *noise,
            *[f"base.{k}" for k in BASE_FIELDS]]


def varied_scenario(scenario: str | Path, variation: Iterable[tuple[str, Value]]) -> Scenario:
    """The scenario file ``scenario`` with the variation's values put in its tables and the
    whole validated by the scenario checker (module notes)."""
    variation = tuple(variation)
    allowed = variation_keys()
    path = scenario_path(scenario)
    data = read_toml(path, ScenarioError, "scenario")
    for key, value in variation:
        if key not in allowed:
            raise SweepError(f"variation '{key}': unknown (allowed: {', '.join(allowed)})")
        group, _, name = key.partition(".")
        if not name:
            data[group] = value
        else:
            table = data.setdefault(group, {})
            if not isinstance(table, dict):
                raise SweepError(f"{path}: '{group}': expected a table to vary '{key}' in")
            table[name] = value
    try:
        return scenario_from_dict(data, str(path), path.parent)
    except ScenarioError as exc:
        if not variation:
            raise
        given = ", ".join(f"{k}={v!r}" for k, v in variation)
        raise SweepError(f"variation {given}: {exc}") from exc


def grid(axes: dict[str, list[Value]]) -> list[Variation]:
    """Every combination of the axes' values."""
    if not axes:
        return [()]
    names = list(axes)
    return [tuple(zip(names, combo, strict=True)) for combo in itertools.product(*axes.values())]


def random_sample(ranges: dict[str, tuple[float, float]], count: int, seed: int = 0
                  ) -> list[Variation]:
    """``count`` variations drawn uniformly from the ranges (``seed`` rounded to integers)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        row: list[tuple[str, Value]] = []
        for name, (lo, hi) in ranges.items():
            value = float(rng.uniform(lo, hi))
            row.append((name, round(value) if name == "seed" else value))
        out.append(tuple(row))
    return out


def parsed_conditioning(text: str, unit: StepModel,
                        error: type[UserError] = SweepError) -> tuple[float, float]:
    """The edges of a ``--conditioning PASS:STOP`` option (Hz), checked by
    :func:`check_conditioning`; a malformed one raises ``error``."""
    lo, colon, hi = text.partition(":")
    try:
        if not colon:
            raise ValueError
        edges = (float(lo), float(hi))
    except ValueError as exc:
        raise error(f"--conditioning {text}: expected PASS:STOP in Hz, e.g. 10:20") from exc
    return check_conditioning(edges, unit, f"--conditioning {text}")


def check_conditioning(edges: tuple[float, float], unit: StepModel, source: str
                       ) -> tuple[float, float]:
    """The benchmark's conditioning edges, checked against the seat unit's parameter ranges
    and their order (the unit would otherwise move the stop edge itself)."""
    pass_hz, stop_hz = edges
    check_parameters(unit, {"cond_pass_hz": pass_hz, "cond_stop_hz": stop_hz}, source,
                     "conditioning")
    return float(pass_hz), float(stop_hz)


def check_designs(scenarios: dict[str, Scenario], designs_file: str | Path,
                  names: Iterable[str], conditionings: Iterable[tuple[float, float]]) -> None:
    """Every design of ``names`` and every conditioning checked against the seat unit of every
    scenario's machine, before anything runs: a design that cannot run on one of them would
    fail its cases there and be ranked over fewer cases than the others. The error names the
    scenario and its machine. ``naive`` among ``names`` must be in the file (the load
    reference)."""
    names, conditionings = list(names), list(conditionings)
    checked: set[Any] = set()
    for name, scenario in scenarios.items():
        if scenario.machine in checked:
            continue
        checked.add(scenario.machine)
        unit = unit_model("SalientSeat", scenario.machine)
        designs = load_designs(unit, designs_file)
        if NAIVE in names and NAIVE not in designs:
            raise SweepError(f"{designs_file}: needs a '{NAIVE}' design (the load reference)")
        try:
            for edges in conditionings:
                check_conditioning(edges, unit, f"conditioning {conditioning_label(edges)}")
            for design in names:
                if design not in designs:
                    raise unknown_design(designs_file, design, designs)
                for edges in conditionings:
                    designs[design].parameters_under(conditioning_parameters(edges))
        except UserError as exc:
            machine = scenario.machine
            raise type(exc)(f"{exc} (scenario {name} runs on {machine.source},"
                            f" {machine.n} links)") from exc


def case_settings(case: Case, scenario: Scenario, designs_file: str | Path) -> dict[str, float]:
    """The design's parameters with the benchmark's conditioning on top."""
    designs = load_designs(unit_model("SalientSeat", scenario.machine), designs_file)
    if case.design not in designs:
        raise unknown_design(designs_file, case.design, designs)
    return designs[case.design].parameters_under(conditioning_parameters(case.conditioning))


def conditioning_parameters(edges: tuple[float, float]) -> dict[str, float]:
    """A benchmark's conditioning as the seat unit's parameters."""
    return {"cond_pass_hz": edges[0], "cond_stop_hz": edges[1]}


def case_scores(run: Run) -> dict[str, float]:
    """The flat ``group.metric.signal`` scores of one case's run."""
    table = score_run(run).table
    return {f"{r.group}.{r.metric}.{r.signal}": float(r.value) for r in table.itertuples()}


def case_traces(run: Run) -> pd.DataFrame:
    """The signals the report draws for a case (:data:`TRACE_COLUMNS` the run has)."""
    columns = [c for c in TRACE_COLUMNS if c in run.signals.columns]
    return run.signals[columns].astype(float).reset_index(drop=True)


Simulate = Callable[[Case, Scenario, dict[str, float], dict[str, Path] | None], Run]


def simulate_case(case: Case, scenario: Scenario, settings: dict[str, float],
                  fmus: dict[str, Path] | None = None) -> Run:
    """The case's co-simulation on its backend, through the one scenario runner (the same
    metadata as ``salient-seat run``); FMUs from the build cache unless ``fmus`` names them."""
    unit = unit_model("SalientSeat", scenario.machine)
    design = Design(case.design, settings, unit, "<bench>")
    return run_scenario(scenario, design, backend=case.backend, progress=False, fmus=fmus)


def has_soil_truth(run: Run) -> bool:
    """Whether a run's feel can be scored: it has the soil's counterfactual effect on the seat
    (``true_ddq1_soil``), and that effect is not the same throughout (a scenario whose bucket
    never meets the soil has a truth of 0: there is no feel to keep, and none to miss)."""
    if SOIL_TRUTH not in run.signals.columns:
        return False
    truth = run.signals[SOIL_TRUTH].to_numpy(dtype=float)
    return bool(np.ptp(truth) > 0.0)


def case_row(case: Case, designs_file: str | Path = DEFAULT_DESIGNS,
             fmus: dict[str, Path] | None = None, simulate: Simulate = simulate_case) -> dict:
    """Run and score one case; raises on any failure (see :func:`safe_case_row`). The row
    holds the case's traces under :data:`TRACES`."""
    started = time.perf_counter()
    scenario = varied_scenario(case.scenario, case.variation)
    settings = case_settings(case, scenario, designs_file)
    run = simulate(case, scenario, settings, fmus)
    held = plant_note(run, STATUS_STATE_HELD)
    if held:  # the plant did not integrate this machine: nothing to score it on
        raise SweepError(f"{case.label()}: {held}; the case is not scored")
    row = case_scores(run.with_meta(scenario=scenario.name, design=case.design))
    row["soil_truth"] = float(has_soil_truth(run))
    if "latency" in run.signals.columns:
        row["seat_latency_s"] = float(run.signals["latency"].iloc[-1])
    return row | {"wall_time_s": time.perf_counter() - started, TRACES: case_traces(run)}


def safe_case_row(case: Case, designs_file: str | Path = DEFAULT_DESIGNS,
                  fmus: dict[str, Path] | None = None, simulate: Simulate = simulate_case
                  ) -> dict:
    """:func:`case_row` with the case's identity, ``status`` and any error in the row."""
    base = case.identity()
    try:
        return base | {"status": "ok", "error": ""} | case_row(case, designs_file, fmus,
                                                              simulate)
    except Exception as exc:  # a failed case is a result, not the end of the sweep
        last = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return base | {"status": "failed", "error": last}


def _write_json(path: Path, data: dict) -> None:
    write_atomic(path, json.dumps(data, default=float).encode())


#: The row's column holding :func:`case_inputs_digest`.
INPUTS_DIGEST = "inputs_digest"
#: The packages and C sources whose code a case's result depends on.
_CODE_ROOTS = (Path(__file__).resolve().parents[1], Path(__file__).resolve().parents[2] / "models",
               FMU_SRC)


@cache
def code_digest() -> str:
    """A digest of every source file a case runs (the harness, the models, the FMU layer)."""
    digest = hashlib.sha256()
    for root in _CODE_ROOTS:
        for path in sorted(root.rglob("*")):
            if path.suffix in (".py", ".c", ".h", ".toml") and path.is_file():
                digest.update(str(path.relative_to(root.parent)).encode() + b"\0")
                digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _design_tables(designs_file: str | Path) -> dict:
    try:
        tables = read_toml(designs_file, SweepError, "designs").get("designs", {})
    except SweepError:
        return {}
    return tables if isinstance(tables, dict) else {}


def _scenario_text(scenario: str, variation: Variation) -> str:
    try:
        return repr(varied_scenario(scenario, variation))
    except (UserError, OSError) as exc:
        return f"error: {exc}"


def case_inputs_digest(case: Case, designs_file: str | Path = DEFAULT_DESIGNS,
                       tables: dict | None = None, scenarios: dict | None = None) -> str:
    """A digest of everything a case's result depends on: the case, the scenario as varied
    (its machine's values included), the design's table in ``designs_file`` and
    :func:`code_digest`. A caller digesting many cases passes ``tables`` (that file's
    ``designs`` table, read once) and ``scenarios`` (a dict it keeps, so each scenario and
    variation is read once). A scenario or design that cannot be read digests to its error,
    so the case is run and fails."""
    tables = _design_tables(designs_file) if tables is None else tables
    scenarios = {} if scenarios is None else scenarios
    varied = (case.scenario, case.variation)
    if varied not in scenarios:
        scenarios[varied] = _scenario_text(*varied)
    text = json.dumps([case.key, scenarios[varied], tables.get(case.design), code_digest()],
                      sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def finished_rows(out_dir: Path) -> dict[str, dict]:
    """Rows of the cases already finished in ``out_dir`` (status ok), by key."""
    rows = {}
    for path in sorted((out_dir / "cases").glob("*.json")):
        try:
            row = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            continue
        if row.get("status") == "ok":
            rows[row["key"]] = row
    return rows


def is_bench_directory(path: str | Path) -> bool:
    """True when ``path`` is a folder a benchmark wrote (it holds ``cases/*.json``)."""
    cases = Path(path) / "cases"
    return cases.is_dir() and any(cases.glob("*.json"))


def bench_table(out_dir: str | Path) -> pd.DataFrame:
    """Every case recorded in a benchmark folder (any status), as :func:`run_sweep` returns
    them."""
    rows = []
    for path in sorted((Path(out_dir) / "cases").glob("*.json")):
        try:
            rows.append(json.loads(path.read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            raise SweepError(f"{path}: not a readable case record: {exc}") from exc
    if not rows:
        raise SweepError(f"{out_dir}: no benchmark cases (cases/*.json)")
    return _sorted(pd.DataFrame(rows))


def _sorted(table: pd.DataFrame) -> pd.DataFrame:
    keys = [c for c in ("conditioning", "scenario", "design", "key") if c in table]
    return table.sort_values(keys).reset_index(drop=True)


def traces_path(out_dir: str | Path, key: str) -> Path:
    """Where a case's traces live."""
    return Path(out_dir) / "cases" / f"{key}.parquet"


def read_traces(out_dir: str | Path, key: str) -> pd.DataFrame | None:
    """A finished case's traces, or None when the folder has none for it."""
    path = traces_path(out_dir, key)
    if not path.is_file():
        return None
    return pd.read_parquet(path)


Worker = Callable[[Case, str, dict | None], dict]


def _local(cases: list[Case], designs_file: str, workers: int, record: Callable[[dict], None],
           worker: Worker) -> None:
    """Process pool with at most ``workers`` cases in flight; crashes isolated."""
    pending = list(cases)
    suspects: list[Case] = []
    while pending:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(worker, case, designs_file, None): case for case in pending}
            pending = []
            try:
                for future in as_completed(futures):
                    record(future.result())
            except BrokenProcessPool:
                for future, case in futures.items():
                    if not future.done() or future.exception() is not None:
                        suspects.append(case)
    for case in suspects:  # one at a time, so a crash names its own case
        try:
            with ProcessPoolExecutor(max_workers=1) as pool:
                record(pool.submit(worker, case, designs_file, None).result())
        except BrokenProcessPool:
            record(case.identity() | {"status": "crashed",
                                      "error": "the worker process died running this case"})


def _dask_client(scheduler: str) -> Any:
    """A client of the Dask scheduler at ``scheduler``; one line naming the option and the
    address when there is none to reach."""
    from distributed import Client

    try:
        return Client(scheduler)
    except (OSError, ValueError) as exc:
        reason = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise SweepError(f"--scheduler {scheduler}: cannot reach a Dask scheduler at that"
                         f" address ({reason})") from exc


def _dask(cases: list[Case], designs_file: str, scheduler: str,
          record: Callable[[dict], None], worker: Worker) -> None:
    from distributed import as_completed as dask_completed

    with _dask_client(scheduler) as client:
        futures = client.map(worker, cases, [designs_file] * len(cases), [None] * len(cases),
                             pure=False)
        for future in dask_completed(futures):
            record(future.result())


def run_sweep(
    cases: list[Case],
    out_dir: str | Path,
    designs_file: str | Path = DEFAULT_DESIGNS,
    workers: int | None = None,
    executor: str = "local",
    scheduler: str | None = None,
    worker: Worker = safe_case_row,
    progress: Callable[[int, int], None] | None = None,
) -> pd.DataFrame:
    """Run every case not yet finished in ``out_dir`` and return the whole table (all cases)."""
    out_dir = Path(out_dir)
    done = finished_rows(out_dir)
    tables = _design_tables(designs_file)
    scenarios: dict = {}
    digests = {case.key: case_inputs_digest(case, designs_file, tables, scenarios)
               for case in cases}
    todo = [case for case in dict.fromkeys(cases)
            if done.get(case.key, {}).get(INPUTS_DIGEST) != digests[case.key]]
    total, count = len(todo), 0

    def record(row: dict) -> None:
        nonlocal count
        row[INPUTS_DIGEST] = digests[row["key"]]
        traces = row.pop(TRACES, None)
        if traces is not None:
            write_table(traces, traces_path(out_dir, row["key"]))
        _write_json(out_dir / "cases" / f"{row['key']}.json", row)
        done[row["key"]] = row
        count += 1
        if progress is not None:
            progress(count, total)

    if todo:
        if executor == "dask":
            if not scheduler:
                raise SweepError("--executor dask needs --scheduler ADDRESS")
            _dask(todo, str(designs_file), scheduler, record, worker)
        elif executor == "inline":
            for case in todo:
                record(worker(case, str(designs_file), None))
        elif executor == "local":
            _local(todo, str(designs_file), workers or os.cpu_count() or 1, record, worker)
        else:
            raise SweepError(f"executor '{executor}': expected local, dask or inline")
    wanted = {case.key for case in cases}
    return _sorted(pd.DataFrame([row for key, row in done.items() if key in wanted]))
