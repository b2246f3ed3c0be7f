"""The FMI 2.0 and FMI 3.0 ``modelDescription.xml`` of a :class:`~models.fmu.step_model.StepModel`,
the FMI 3.0 ``sources/buildDescription.xml``, and the constants of the FMUs' run-time behaviour
that the C layer receives through the generated ``model_config.h``.

Made from the same variable table as the C (value reference = place in ``model.variables``:
parameters, then inputs, then outputs). What the FMU does at run time, stated here:

- outputs at a communication point are those of the last internal step, so they depend on no
  input set at that point: ``<Outputs>`` lists no dependencies. At the start time they come from
  the step function evaluated on ``x0`` with the initial inputs: ``<InitialUnknowns>`` list the
  inputs and parameters they depend on, from CasADi's Jacobian sparsity;
- any communication step ``0 <= h <=`` :data:`MAX_COMMUNICATION_STEP` is taken: the internal steps
  lie on the grid ``startTime + k·step_size`` and ``doStep(t, h)`` runs those in ``(t, t + h]``
  (:data:`GRID_TOLERANCE`); said in the description, in a vendor annotation (2.0) and by
  ``CoSimulation/@fixedInternalStepSize`` (3.0).

FMI 3.0 names the types Float64, Int32 and Boolean (our Real, Integer, Boolean), lists
variables as typed elements and refers to them by value reference in ``<ModelStructure>``.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from typing import NamedTuple

import casadi as ca

from models.fmu.step_model import StepModel, Variable

#: An internal step belongs to the communication step ``(t, t + h]`` that holds its grid time
#: within this fraction of an internal step (plus four ulps of ``t``), ``t`` the FMU's own time
#: (the start time plus the sum of the steps' ``h``, fmu_src/fmu_core.c); a step may end
#: this much (relative) past a defined ``stopTime``, as masters round their last point.
GRID_TOLERANCE = 1e-9
#: Relative tolerance (of ``|t|``, on top of ``GRID_TOLERANCE`` of a step) with which a
#: ``currentCommunicationPoint`` must meet the end of the previous communication step: some
#: 45 ulps, the rounding of any master's ``t0 + k·h`` or ``t += h``, not a skipped interval.
TIME_TOLERANCE = 1e-14
#: The longest communication step (s) one ``doStep`` takes: it bounds the work of one call
#: (``MAX_COMMUNICATION_STEP / step_size`` internal steps); a longer one is refused with Error.
MAX_COMMUNICATION_STEP = 3600.0


class LogCategory(NamedTuple):
    """One log category of the C layer: its name, the C macro of its bit (``model_config.h``),
    what it lets through, and whether it is on after an FMI 2.0 instantiation with ``loggingOn``
    true and after one with ``loggingOn`` false (FMI 3.0's ``loggingOn`` true switches on every
    category, as that standard says)."""

    name: str
    macro: str
    description: str
    with_logging_on: bool
    with_logging_off: bool


#: The log categories the C layer knows, in the order of their bits.
LOG_CATEGORIES = (
    LogCategory("logStatusWarning", "FMU_LOG_WARNING",
                "Messages of calls that return fmi2Warning", True, False),
    LogCategory("logStatusDiscard", "FMU_LOG_DISCARD",
                "Messages of calls that return fmi2Discard", True, False),
    LogCategory("logStatusError", "FMU_LOG_ERROR",
                "Messages of calls that return fmi2Error (on even with logging off)", True, True),
    LogCategory("logStatusFatal", "FMU_LOG_FATAL",
                "Messages of calls that return fmi2Fatal (on even with logging off)", True, True),
    LogCategory("logCalls", "FMU_LOG_CALLS",
                "Every fmi2 call with its arguments (FMI 2.0: not switched on by loggingOn at"
                " instantiation; FMI 3.0: loggingOn switches on every category)", False, False),
)
#: The name that switches on every category (fmi2SetDebugLogging with no category does too).
LOG_ALL = ("logAll", "All of the above, logCalls included")

_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _units(**exponents: int) -> dict[str, int]:
    return dict(exponents)


#: Unit symbols a unit string may be built from: symbol -> (base exponents, factor).
_ATOMS: dict[str, tuple[dict[str, int], float]] = {
    "1": ({}, 1.0),
    "kg": (_units(kg=1), 1.0),
    "g": (_units(kg=1), 1e-3),
    "t": (_units(kg=1), 1e3),
    "m": (_units(m=1), 1.0),
    "mm": (_units(m=1), 1e-3),
    "s": (_units(s=1), 1.0),
    "ms": (_units(s=1), 1e-3),
    "min": (_units(s=1), 60.0),
    "h": (_units(s=1), 3600.0),
    "A": (_units(A=1), 1.0),
    "K": (_units(K=1), 1.0),
    "mol": (_units(mol=1), 1.0),
    "cd": (_units(cd=1), 1.0),
    "rad": (_units(rad=1), 1.0),
    "deg": (_units(rad=1), math.pi / 180.0),
    "Hz": (_units(s=-1), 1.0),
    "N": (_units(kg=1, m=1, s=-2), 1.0),
    "kN": (_units(kg=1, m=1, s=-2), 1e3),
    "Pa": (_units(kg=1, m=-1, s=-2), 1.0),
    "bar": (_units(kg=1, m=-1, s=-2), 1e5),
    "J": (_units(kg=1, m=2, s=-2), 1.0),
    "W": (_units(kg=1, m=2, s=-3), 1.0),
}

#: Display units offered where people think in other units than the SI ones the FMU computes
#: in (models/README.md §1: degrees for angles; forces in kN, torques in kN·m): unit -> display
#: unit. The conversion factor comes from the unit parser (:func:`display_factor`).
DISPLAY_UNITS = {"rad": "deg", "rad/s": "deg/s", "rad/s2": "deg/s2", "N": "kN", "N.m": "kN.m"}

_TOKEN = re.compile(r"\s*(?:([A-Za-z]+|1)(-?\d+)?|([./()]))")


def _symbol(symbol: str, unit: str, extra: dict[str, str]) -> tuple[dict[str, int], float]:
    if symbol in extra:
        return parse_unit(symbol, extra)
    if symbol in _ATOMS:
        return _ATOMS[symbol]
    raise ValueError(
        f"unit '{unit}': unknown symbol '{symbol}' (known: {', '.join(_ATOMS)};"
        " define others in StepModel.units)"
    )


def _product(tokens: list[tuple[str, str, str]], unit: str, extra: dict[str, str]):
    """expression := factor (('.' | '/') factor)*, factor := symbol[power] | '(' expression ')';
    '/' divides every factor after it (``N.m.s/rad``: rad alone; ``m/s.s`` = m/s2)."""
    exponents: dict[str, int] = {}
    factor, sign = 1.0, 1
    while True:
        if not tokens:
            raise ValueError(f"unit '{unit}': incomplete")
        symbol, power_text, operator = tokens.pop(0)
        if operator == "(":
            base, scale = _product(tokens, unit, extra)
            if not tokens or tokens.pop(0)[2] != ")":
                raise ValueError(f"unit '{unit}': unbalanced parentheses")
            power = sign
        elif symbol:
            base, scale = _symbol(symbol, unit, extra)
            power = sign * int(power_text or 1)
        else:
            raise ValueError(f"unit '{unit}': unexpected '{operator}'")
        for name, exponent in base.items():
            exponents[name] = exponents.get(name, 0) + power * exponent
        factor *= scale**power
        if not tokens or tokens[0][2] == ")":
            return exponents, factor
        operator = tokens.pop(0)[2]
        if operator == "/":
            sign = -1
        elif operator != ".":
            raise ValueError(f"unit '{unit}': expected '.' or '/', got '{operator}'")


def parse_unit(unit: str, extra: dict[str, str] | None = None) -> tuple[dict[str, int], float]:
    """Base-unit exponents and factor of a unit string such as ``N.m.s/rad`` or ``1/(s.rad)``.

    ``extra`` maps further unit names to a definition ``"[factor] expression"`` in known units
    (the :attr:`StepModel.units` table), e.g. ``{"l": "0.001 m3"}``.
    """
    extra = extra or {}
    if unit in extra:
        factor_text, _, expression = extra[unit].strip().partition(" ")
        try:
            factor = float(factor_text)
        except ValueError:
            factor, expression = 1.0, extra[unit].strip()
        inner = {k: v for k, v in extra.items() if k != unit}
        exponents, scale = parse_unit(expression.strip() or "1", inner)
        return exponents, factor * scale
    tokens, position = [], 0
    while position < len(unit.rstrip()):
        match = _TOKEN.match(unit, position)
        if not match or match.end() == position:
            raise ValueError(f"unit '{unit}': cannot read '{unit[position:]}'")
        tokens.append((match.group(1) or "", match.group(2) or "", match.group(3) or ""))
        position = match.end()
    exponents, factor = _product(tokens, unit, extra)
    if tokens:
        raise ValueError(f"unit '{unit}': unbalanced parentheses")
    return {k: v for k, v in exponents.items() if v}, factor


def display_factor(unit: str, display: str, extra: dict[str, str] | None = None) -> float:
    """``factor`` of FMI's DisplayUnit: a value in ``display`` is ``factor`` times the value in
    ``unit`` (``rad`` -> ``deg``: 180/π; ``N`` -> ``kN``: 0.001)."""
    exponents, factor = parse_unit(unit, extra)
    display_exponents, display_scale = parse_unit(display, extra)
    if exponents != display_exponents:
        raise ValueError(f"display unit '{display}' is not a unit of the same kind as '{unit}'")
    return factor / display_scale


def default_experiment(model: StepModel) -> ET.Element:
    """``<DefaultExperiment>``: start 0, the model's stop time, its internal step (FMI 2.0 and
    3.0 alike), so that a tool that just simulates gets a run of the whole record."""
    return ET.Element("DefaultExperiment", startTime="0.0", stopTime=_number(model.stop_time),
                      stepSize=_number(model.step_size))


def _number(value: float) -> str:
    return repr(float(value))


def _start_text(variable: Variable) -> str:
    start = 0.0 if variable.start is None else variable.start
    if variable.type == "Boolean":
        return "true" if start else "false"
    if variable.type == "Integer":
        return str(int(start))
    return _number(start)


def _set_value_attributes(element: ET.Element, variable: Variable) -> ET.Element:
    """unit/displayUnit, start and min/max of a variable: the same in FMI 2.0 and 3.0."""
    if variable.type == "Real" and variable.unit:
        element.set("unit", variable.unit)
        if variable.unit in DISPLAY_UNITS:
            element.set("displayUnit", DISPLAY_UNITS[variable.unit])
    if variable.causality != "output":
        element.set("start", _start_text(variable))
    if variable.type != "Boolean":
        as_text = _number if variable.type == "Real" else (lambda v: str(int(v)))
        if variable.min is not None:
            element.set("min", as_text(variable.min))
        if variable.max is not None:
            element.set("max", as_text(variable.max))
    return element


def _type_element(variable: Variable) -> ET.Element:
    return _set_value_attributes(ET.Element(variable.type), variable)


def _unit_definitions(model: StepModel, extra: Iterable[str] = ()) -> ET.Element:
    root = ET.Element("UnitDefinitions")
    names = sorted({v.unit for v in model.variables if v.unit and v.type == "Real"} | set(extra))
    for name in names:
        exponents, factor = parse_unit(name, model.units)
        unit = ET.SubElement(root, "Unit", name=name)
        base = ET.SubElement(unit, "BaseUnit")
        for symbol in _BASE_UNITS:
            if symbol in exponents:
                base.set(symbol, str(exponents[symbol]))
        if factor != 1.0:
            base.set("factor", _number(factor))
        if name in DISPLAY_UNITS:
            display = DISPLAY_UNITS[name]
            ET.SubElement(unit, "DisplayUnit", name=display,
                          factor=_number(display_factor(name, display, model.units)))
    return root


def initial_dependencies(model: StepModel) -> list[tuple[list[int], list[int]]]:
    """For each output, the (inputs, parameters) its start-time value depends on (0-based).

    The start-time outputs are ``step(x0(p), u, p, c(p)).y``; the dependencies are the
    structural non-zeros of its Jacobian with respect to ``u`` and ``p``.
    """
    u = ca.MX.sym("u", model.step.numel_in(1))
    p = ca.MX.sym("p", model.step.numel_in(2))
    x0, c = model.init(p)
    _, y = model.step(x0, u, p, c)
    y0 = ca.Function("y0", [u, p], [y])
    su, sp = y0.jac_sparsity(0, 0), y0.jac_sparsity(0, 1)
    rows_u = [set() for _ in range(y.numel())]
    rows_p = [set() for _ in range(y.numel())]
    for pattern, rows in ((su, rows_u), (sp, rows_p)):
        for row, col in zip(*pattern.get_triplet(), strict=True):
            rows[row].add(col)
    return [(sorted(a), sorted(b)) for a, b in zip(rows_u, rows_p, strict=True)]


def model_description(
    model: StepModel,
    guid: str,
    source_files: Iterable[str],
    generation_tool: str,
    version: str | None = None,
) -> str:
    """The modelDescription.xml text (deterministic: same inputs, same bytes)."""
    step_text = _number(model.step_size)
    description = _description_text(model, 2)
    root = ET.Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName=model.identifier,
        guid=guid,
        description=description,
        generationTool=generation_tool,
        variableNamingConvention="structured",
        numberOfEventIndicators="0",
    )
    if version:
        root.set("version", version)
    cosim = ET.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=model.identifier,
        needsExecutionTool="false",
        canHandleVariableCommunicationStepSize="true",
        canInterpolateInputs="false",
        maxOutputDerivativeOrder="0",
        canRunAsynchronuously="false",
        canBeInstantiatedOnlyOncePerProcess="false",
        canNotUseMemoryManagementFunctions="false",
        canGetAndSetFMUstate="true",
        canSerializeFMUstate="true",
        providesDirectionalDerivative="false",
    )
    sources = ET.SubElement(cosim, "SourceFiles")
    for name in source_files:
        ET.SubElement(sources, "File", name=name)
    units = _unit_definitions(model)
    if len(units):
        root.append(units)
    categories = ET.SubElement(root, "LogCategories")
    for name, text in log_category_rows(2):
        ET.SubElement(categories, "Category", name=name, description=text)
    root.append(default_experiment(model))
    tool = ET.SubElement(ET.SubElement(root, "VendorAnnotations"), "Tool", name="salient-seat")
    ET.SubElement(
        tool, "InternalStep", size=step_text, gridTolerance=f"{GRID_TOLERANCE:g}",
        maxCommunicationStep=_number(MAX_COMMUNICATION_STEP),
    )

    variables = ET.SubElement(root, "ModelVariables")
    index = {}
    for vr, v in enumerate(model.variables):
        index[v.name] = vr + 1
        attributes = {
            "name": v.name,
            "valueReference": str(vr),
            "description": v.description,
            "causality": v.causality,
            "variability": v.resolved_variability,
        }
        if v.causality == "parameter":
            attributes["initial"] = "exact"
        elif v.causality == "output":
            attributes["initial"] = "calculated"
        scalar = ET.SubElement(variables, "ScalarVariable", attributes)
        scalar.append(_type_element(v))

    structure = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for v, (on_u, on_p) in zip(model.outputs, initial_dependencies(model), strict=True):
        ET.SubElement(outputs, "Unknown", index=str(index[v.name]), dependencies="")
        knowns = sorted(
            [index[model.inputs[i].name] for i in on_u]
            + [index[model.parameters[i].name] for i in on_p]
        )
        ET.SubElement(
            initial, "Unknown", index=str(index[v.name]), dependencies=" ".join(map(str, knowns))
        )
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


#: FMI 3.0 names of the variable types.
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def time_vr(model: StepModel) -> int:
    """Value reference of FMI 3.0's independent variable ``time``: the one after the table."""
    return len(model.variables)


def log_category_rows(fmi_version: int) -> list[tuple[str, str]]:
    """(name, description) of every category the modelDescription lists, ``logAll`` last."""
    rows = [(c.name, c.description) for c in LOG_CATEGORIES] + [LOG_ALL]
    return [(name, text.replace("fmi2", f"fmi{fmi_version}")) for name, text in rows]


def _description_text(model: StepModel, fmi_version: int) -> str:
    step_text = _number(model.step_size)
    return (
        f"{model.description} Co-simulation with internal steps of {step_text} s on the grid"
        f" startTime + k*{step_text} s: a communication step (t, t + h] of any size"
        f" 0 <= h <= {MAX_COMMUNICATION_STEP:g} s runs the internal steps whose grid time lies"
        " in it (none for h = 0), with the inputs held; the outputs are those of the last"
        " internal step, held until the next one."
    )


def _variable_3(variable: Variable, vr: int) -> ET.Element:
    element = ET.Element(FMI3_TYPES[variable.type], {
        "name": variable.name,
        "valueReference": str(vr),
        "description": variable.description,
        "causality": variable.causality,
        "variability": variable.resolved_variability,
    })
    if variable.causality == "parameter":
        element.set("initial", "exact")
    elif variable.causality == "output":
        element.set("initial", "calculated")
    return _set_value_attributes(element, variable)


def _model_structure_3(model: StepModel) -> ET.Element:
    structure = ET.Element("ModelStructure")
    vr = {v.name: i for i, v in enumerate(model.variables)}
    dependencies = initial_dependencies(model)
    for v in model.outputs:
        ET.SubElement(structure, "Output", valueReference=str(vr[v.name]), dependencies="")
    for v, (on_u, on_p) in zip(model.outputs, dependencies, strict=True):
        knowns = sorted([vr[model.inputs[i].name] for i in on_u]
                        + [vr[model.parameters[i].name] for i in on_p])
        ET.SubElement(structure, "InitialUnknown", valueReference=str(vr[v.name]),
                      dependencies=" ".join(map(str, knowns)))
    return structure


def model_description_3(
    model: StepModel,
    instantiation_token: str,
    generation_tool: str,
    version: str | None = None,
) -> str:
    """The FMI 3.0 modelDescription.xml text (deterministic: same inputs, same bytes)."""
    root = ET.Element(
        "fmiModelDescription",
        fmiVersion="3.0",
        modelName=model.identifier,
        instantiationToken=instantiation_token,
        description=_description_text(model, 3),
        generationTool=generation_tool,
        variableNamingConvention="structured",
    )
    if version:
        root.set("version", version)
    ET.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=model.identifier,
        needsExecutionTool="false",
        canBeInstantiatedOnlyOncePerProcess="false",
        canGetAndSetFMUState="true",
        canSerializeFMUState="true",
        providesDirectionalDerivatives="false",
        providesAdjointDerivatives="false",
        providesPerElementDependencies="false",
        canHandleVariableCommunicationStepSize="true",
        fixedInternalStepSize=_number(model.step_size),
        maxOutputDerivativeOrder="0",
        providesIntermediateUpdate="false",
        mightReturnEarlyFromDoStep="false",
        canReturnEarlyAfterIntermediateUpdate="false",
        hasEventMode="false",
        providesEvaluateDiscreteStates="false",
    )
    units = _unit_definitions(model, extra=("s",))  # the unit of 'time'
    if len(units):
        root.append(units)
    categories = ET.SubElement(root, "LogCategories")
    for name, text in log_category_rows(3):
        ET.SubElement(categories, "Category", name=name, description=text)
    root.append(default_experiment(model))
    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", name="time", valueReference=str(time_vr(model)),
                  description="Simulation time", causality="independent",
                  variability="continuous", unit="s")
    for vr, v in enumerate(model.variables):
        variables.append(_variable_3(v, vr))
    root.append(_model_structure_3(model))
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


def build_description(model: StepModel, source_files: Iterable[str]) -> str:
    """``sources/buildDescription.xml`` (FMI 3.0): how to compile the sources into the binary.

    No preprocessor definitions: without ``FMI3_FUNCTION_PREFIX`` the entry points keep their
    standard names and are exported, which is what an importer loading the shared library looks
    up (fmpy's build, ``fmpy.build.build_platform_binary``, defines nothing on Linux). A tool
    that links the sources into a larger binary defines the prefix itself.
    """
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ET.SubElement(
        root, "BuildConfiguration", modelIdentifier=model.identifier,
        description="Shared library with the fmi3 entry points (C99)",
    )
    files = ET.SubElement(configuration, "SourceFileSet", language="C99")
    for name in source_files:
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(configuration, "Library", name="m", description="the C math library")
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


def _bound_text(variable: Variable, bound: float | None) -> str:
    """A min or max as the table shows it: whole for an Integer (the seed's 2147483646, not
    2.14748e+09), short otherwise; empty where there is none."""
    if bound is None:
        return ""
    return str(int(bound)) if variable.type == "Integer" else f"{bound:g}"


def variable_rows(model: StepModel) -> list[dict[str, str]]:
    """The variable table as text rows (for documentation/index.html and the README)."""
    rows = []
    for vr, v in enumerate(model.variables):
        rows.append({
            "name": v.name,
            "vr": str(vr),
            "causality": v.causality,
            "variability": v.resolved_variability,
            "type": v.type,
            "unit": v.unit or "",
            "start": "" if v.causality == "output" else _start_text(v),
            "min": _bound_text(v, v.min),
            "max": _bound_text(v, v.max),
            "description": v.description,
        })
    return rows


def variables_markdown(model: StepModel) -> str:
    """The variable table as a Markdown table."""
    rows = variable_rows(model)
    header = list(rows[0]) if rows else []
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r[k].replace("|", "\\|") for k in header) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def documentation_html(model: StepModel, fmi_version: int = 2) -> str:
    """``documentation/index.html``: what the FMU does at run time and its variable table."""
    from html import escape

    rows = variable_rows(model)
    header = "".join(f"<th>{escape(k)}</th>" for k in (rows[0] if rows else {}))
    body = "\n".join(
        "<tr>" + "".join(f"<td>{escape(value)}</td>" for value in row.values()) + "</tr>"
        for row in rows
    )
    step = _number(model.step_size)
    fmi = f"fmi{fmi_version}"
    leave_init = "fmi3ExitInitializationMode" if fmi_version == 3 else "fmi2ExitInitializationMode"
    setup = "fmi3EnterInitializationMode" if fmi_version == 3 else "fmi2SetupExperiment"
    pairs = ""
    if model.ordered:
        listed = ", ".join(f"<code>{escape(pair.low)}</code> {'&le;' if pair.equal else '&lt;'}"
                           f" <code>{escape(pair.high)}</code>" for pair in model.ordered)
        pairs = (f"<li>Parameters that must be ordered: {listed}; an inconsistent pair is"
                 f" refused with {fmi}Error naming both, at <code>{leave_init}</code> and when a"
                 " tunable parameter is set.</li>")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{escape(model.identifier)}</title></head>
<body>
<h1>{escape(model.identifier)}</h1>
<p>{escape(model.description)}</p>
<h2>Co-simulation</h2>
<ul>
<li>FMI {fmi_version}.0 co-simulation. The internal steps of {step} s lie on the grid
startTime + k&middot;{step} s. <code>{fmi}DoStep(t, h)</code> takes any step 0 &lt; h &le;
{MAX_COMMUNICATION_STEP:g} s (a longer one is refused: split it) and runs every internal step
whose grid time lies in (t, t + h] (within {GRID_TOLERANCE:g} of a step), with the inputs set
before the call held; <code>t</code> is here the FMU's own time, the start time plus the sum of
the steps' <code>h</code>, so a master's rounding of its time (<code>t += h</code> at any start
time) never adds or drops an internal step. The outputs are those of the last internal step
run, held until the next one: at a communication point between grid points the master reads
the outputs of the grid point before it; a step that holds no grid point changes no output.
The master's <code>t</code> must meet the end of the previous step (relative tolerance
{TIME_TOLERANCE:g}, plus {GRID_TOLERANCE:g} of a step); with a stop time defined in
<code>{setup}</code>, a step past it is refused.</li>
<li>After <code>{leave_init}</code> the outputs are those of the step function on
the initial state with the initial inputs (the state does not advance). After each
<code>{fmi}DoStep</code> they are those of its last internal step: outputs at a communication
point do not depend on inputs set at that point.</li>
<li>Fixed parameters can be set until initialization ends; tunable parameters also between
steps (the state is kept). Parameters outside [min, max] or not finite are rejected.</li>
{pairs}
<li>FMU states can be saved, restored and serialized (versioned, little-endian byte layout);
a restored state is checked like a set: parameters in range and ordered, a mode this FMU can be
in.</li>
<li>Log categories: {", ".join(name for name, _ in log_category_rows(fmi_version))}.</li>
</ul>
<h2>Variables</h2>
<table border="1" cellspacing="0" cellpadding="3">
<tr>{header}</tr>
{body}
</table>
</body></html>
"""
