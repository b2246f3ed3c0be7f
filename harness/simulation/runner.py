"""One run through the seat unit with a design, and the metadata that says what made it.

:func:`run_scenario` (scenario driver → plant → SalientSeat) and :func:`run_recorded_log`
(a recorded log → SalientSeat) are what ``run``, ``main`` and the benchmark call, so every
run's ``run.json`` has the same fields (``harness/README.md``, run directories): ``scenario``,
``scenario_file``, ``duration`` (or ``log`` and ``log_notes``), ``design``, ``designs_file``,
``parameters`` (the design's, with the overrides on top), ``machine``, ``n``, ``dt``,
``backend`` (with ``fmi_version`` for the FMU backend) and ``wall_time_s``; a scenario run
whose plant reported anything but "ok" also ``plant_notes`` (:func:`plant_notes`).

``backend`` is ``"fmu"`` (the units' FMU binaries through fmpy, from the build cache; FMI 2.0 by
default, FMI 3.0 with ``fmi_version=3``, the same signals) or ``"direct"`` (the same CasADi
functions compiled in process).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from harness.designs import Design, check_parameters
from harness.errors import OptionError
from harness.logs import LogRecord
from harness.runs import Run
from harness.scenario import Scenario, scenario_record
from models.fmu.build import FMI_VERSIONS, ensure_fmu
from models.fmu.registry import unit_model
from models.machine import Machine
from models.plant.model import SIGNAL_COLUMNS, STATUS_INPUT_HELD, STATUS_STATE_HELD

BACKENDS = ("fmu", "direct")
#: The FMI version of the FMU backend when none is asked for.
DEFAULT_FMI_VERSION = 2


def seat_parameters(machine: Machine, design: Design, overrides: dict[str, Any] | None = None,
                    source: str = "--set") -> dict[str, float]:
    """The design's parameters for ``machine`` with ``overrides`` on top, all checked
    (:func:`harness.designs.check_parameters`; ``source`` names where the overrides came
    from)."""
    unit = unit_model("SalientSeat", machine)
    if design.unit is not unit:
        design = Design(design.name, design.entries, unit, design.source, design.description)
    extra = check_parameters(unit, overrides or {}, source, "override", design.parameters)
    return design.parameters | extra


def _backend(backend: str) -> str:
    if backend not in BACKENDS:
        raise OptionError(f"--backend {backend}: expected one of {', '.join(BACKENDS)}")
    return backend


def fmi_version_of(backend: str, fmi_version: int | None) -> int | None:
    """The FMI version a run on ``backend`` uses: ``fmi_version`` (2 or 3; default 2) for the
    FMU backend; None for the direct backend, which refuses one (it runs no FMU)."""
    if _backend(backend) == "direct":
        if fmi_version is not None:
            raise OptionError(f"--fmi-version {fmi_version}: only the fmu backend runs FMUs"
                              " (drop --fmi-version or use --backend fmu)")
        return None
    if fmi_version is None:
        return DEFAULT_FMI_VERSION
    if fmi_version not in FMI_VERSIONS:
        raise OptionError(f"--fmi-version {fmi_version}: expected one of"
                          f" {', '.join(map(str, FMI_VERSIONS))}")
    return fmi_version


def absolute_source(source: str) -> str:
    """A file's path made absolute (so a run read from another folder still finds it); a
    source that is no file (``<memory>``, ``<bench>``) as it is."""
    path = Path(source)
    return str(path.resolve()) if path.is_file() else source


def _meta(design: Design, parameters: dict[str, float], machine: Machine, dt: float,
          backend: str, started: float) -> dict[str, Any]:
    return {"design": design.name, "designs_file": absolute_source(design.source),
            "parameters": parameters, "machine": absolute_source(machine.source),
            "n": machine.n, "dt": dt, "backend": backend,
            "wall_time_s": round(time.perf_counter() - started, 3)}


def run_scenario(scenario: Scenario, design: Design, overrides: dict[str, Any] | None = None,
                 backend: str = "fmu", progress: bool | None = None,
                 fmus: dict[str, Path] | None = None, fmi_version: int | None = None) -> Run:
    """``scenario`` through the plant and the seat unit with ``design`` (module docstring).

    ``fmus`` may name the FMU files to use (``ExcavatorPlant``, ``SalientSeat``: a machine
    maker's own plant, say; their own FMI version is the run's); by default both come from the
    build cache, in ``fmi_version`` (:func:`fmi_version_of`)."""
    from harness.simulation.direct import run_direct
    from harness.simulation.fmpy_master import run_fmu

    started = time.perf_counter()
    machine = scenario.machine
    version = fmi_version_of(backend, fmi_version)
    parameters = seat_parameters(machine, design, overrides)
    seat = unit_model("SalientSeat", machine)
    if backend == "fmu":
        fmus = fmus or {"ExcavatorPlant": ensure_fmu(unit_model("ExcavatorPlant", machine),
                                                     version),
                        "SalientSeat": ensure_fmu(seat, version)}
        run = run_fmu(scenario, parameters, fmus["ExcavatorPlant"], fmus["SalientSeat"],
                      progress=progress)
    else:
        run = run_direct(scenario, parameters)
    notes = plant_notes(run)
    return run.with_meta(
        scenario=scenario.name, scenario_file=str(Path(scenario.source).resolve()),
        **scenario_record(scenario), duration=scenario.duration,
        **_meta(design, parameters, machine, seat.step_size, backend, started),
        **({"plant_notes": notes} if notes else {}))


#: The run's column of the plant's ``status``.
PLANT_STATUS = SIGNAL_COLUMNS["status"]


#: What each bit of the plant's ``status`` says of a run (models/README.md §6).
PLANT_STATUS_NOTES = {
    STATUS_STATE_HELD: "held its state (its integration left the finite range: the machine's"
                       " parameters ask for dynamics its 0.5 ms sub-step cannot resolve)",
    STATUS_INPUT_HELD: "held a non-finite valve command",
}


def plant_note(run: Run, bit: int) -> str | None:
    """What the plant's ``status`` bit ``bit`` says of the run, how many steps and from
    when; None when it never set it (or the run has no plant)."""
    if PLANT_STATUS not in run.signals.columns:
        return None
    status = run.signals[PLANT_STATUS].to_numpy(dtype=float).astype(np.int64)
    steps = np.flatnonzero(status & bit)
    if not steps.size:
        return None
    t = run.signals["t"].to_numpy(dtype=float)
    return (f"the plant {PLANT_STATUS_NOTES[bit]} on {steps.size} of {status.size} steps,"
            f" from t = {t[steps[0]]:g} s (plant_status {bit})")


def plant_notes(run: Run) -> list[str]:
    """What the plant's ``status`` says of the run beyond "ok", one line per bit set."""
    return [note for bit in PLANT_STATUS_NOTES if (note := plant_note(run, bit))]


def run_recorded_log(record: LogRecord, source: str, machine: Machine, design: Design,
                     overrides: dict[str, Any] | None = None, backend: str = "fmu",
                     progress: bool | None = None, fmi_version: int | None = None) -> Run:
    """A recorded log (read from ``source``) through the seat unit with ``design`` (on the FMU
    backend through the SalientSeat FMU of ``fmi_version``, :func:`fmi_version_of`)."""
    from harness.simulation.direct import run_log
    from harness.simulation.fmpy_master import run_log_fmu

    started = time.perf_counter()
    version = fmi_version_of(backend, fmi_version)
    parameters = seat_parameters(machine, design, overrides)
    seat = unit_model("SalientSeat", machine)
    if backend == "fmu":
        run = run_log_fmu(record, machine, parameters, ensure_fmu(seat, version),
                          progress=progress)
    else:
        run = run_log(record, machine, parameters)
    return run.with_meta(log=absolute_source(source),
                         duration=round(len(record.t) * seat.step_size, 9),
                         **_meta(design, parameters, machine, seat.step_size, backend, started))
