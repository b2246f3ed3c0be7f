"""The contract between a model's step function and the FMU exporter.

A co-simulation unit is one pair of CasADi functions and one variable table:

- ``init(p) -> (x0, c)``: initial state and derived constants (filter coefficients and the
  like) from the parameter vector; evaluated at the end of initialisation and again whenever a
  tunable parameter changes (``x`` is then kept, only ``c`` is replaced).
- ``step(x, u, p, c) -> (x_next, y)``: one internal step of ``step_size`` seconds.

``inputs``, ``outputs`` and ``parameters`` list the FMU variables in the order of ``u``, ``y``
and ``p``. Integer and Boolean variables travel as doubles in the vectors; the FMI layer casts.
``ordered`` lists the parameter pairs (:class:`OrderedPair`) that must satisfy ``lower < upper``
(or ``lower <= upper`` for bounds that may coincide): the FMU refuses a violating pair (at the
end of initialisation, when a tunable parameter is set, on restoring a state) and
:func:`check_parameter_order` applies the same pairs in Python.
``held_input_flag`` names a slot of ``x`` through which the FMU tells the step function that an
internal step reuses the inputs of the one before within one communication step
(models/README.md §5). ``branches`` (:class:`StepBranches`) splits ``step`` into two functions
chosen by a fixed Boolean parameter, so that the FMU's C evaluates only the one it runs. The
generated C, the modelDescription.xml and the Python reference are all made from this one
object, so nothing is written twice.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import casadi as ca
import numpy as np

from models.errors import UserError
from models.sampling import DEFAULT_STOP_TIME

Causality = Literal["input", "output", "parameter"]
Variability = Literal["continuous", "discrete", "fixed", "tunable"]
VarType = Literal["Real", "Integer", "Boolean"]


@dataclass(frozen=True)
class Variable:
    """One FMU variable: its place in ``u``, ``y`` or ``p`` is its place in the table."""

    name: str
    causality: Causality
    description: str
    unit: str | None = None
    type: VarType = "Real"
    variability: Variability | None = None
    start: float | None = None
    min: float | None = None
    max: float | None = None

    @property
    def resolved_variability(self) -> Variability:
        if self.variability is not None:
            return self.variability
        if self.causality == "parameter":
            return "fixed"
        return "continuous" if self.type == "Real" else "discrete"


def parameter(name: str, description: str, start: float, unit: str | None = None,
              lo: float | None = None, hi: float | None = None, *, type_: VarType = "Real",
              tunable: bool = False) -> Variable:
    """A parameter of the table: fixed unless ``tunable``, its start value a float."""
    return Variable(name, "parameter", description, unit, type_,
                    "tunable" if tunable else "fixed", float(start), lo, hi)


@dataclass(frozen=True)
class Terminal:
    """A named group of variables (FMI 3.0 terminals): ``members`` pairs a member name with a
    variable name; ``kind`` lets a tool match terminals of two FMUs."""

    name: str
    kind: str
    description: str
    members: tuple[tuple[str, str], ...]


class OrderedPair(NamedTuple):
    """Two parameters, by name, that must be ordered: ``low < high``, or ``low <= high`` where
    ``equal`` is true (the bounds of a range, which may coincide to fix a value)."""

    low: str
    high: str
    equal: bool = False

    def holds(self, low: float, high: float) -> bool:
        """Whether the values ``low`` and ``high`` of the pair are in order."""
        return low <= high if self.equal else low < high

    @property
    def relation(self) -> str:
        """What the lower one must be, in a message: "below" or "at most"."""
        return "at most" if self.equal else "below"


@dataclass(frozen=True)
class StepBranches:
    """``step`` as two functions of its signature, one of them chosen by a fixed Boolean
    parameter: ``functions[0]`` where it is false, ``functions[1]`` where it is true."""

    parameter: str
    functions: tuple[ca.Function, ca.Function]

    def switch(self, name: str) -> ca.Function:
        """``name(b, x, u, p, c)``: ``functions[1]`` where ``b`` (the parameter's value) is
        nonzero, else ``functions[0]``; only the one chosen is evaluated (the FMU's C calls this
        with ``b`` pointing at the parameter's place in ``p``)."""
        return ca.Function.if_else(name, self.functions[1], self.functions[0])

    def step(self, parameters: tuple[Variable, ...]) -> ca.Function:
        """``step(x, u, p, c)``: :meth:`switch` called with the parameter's value in ``p``."""
        first = self.functions[0]
        x, u, p, c = (ca.MX.sym(first.name_in(i), first.sparsity_in(i)) for i in range(4))
        index = [v.name for v in parameters].index(self.parameter)
        x_next, y = self.switch("step_switch")(p[index], x, u, p, c)
        return ca.Function("step", [x, u, p, c], [x_next, y], ["x", "u", "p", "c"],
                           ["x_next", "y"])


@dataclass(frozen=True)
class StepModel:
    """A co-simulation unit defined once in CasADi (see the module docstring)."""

    identifier: str
    description: str
    step_size: float
    init: ca.Function
    step: ca.Function
    inputs: tuple[Variable, ...]
    outputs: tuple[Variable, ...]
    parameters: tuple[Variable, ...]
    units: dict[str, str] = field(default_factory=dict)
    stop_time: float = DEFAULT_STOP_TIME
    """End of the run the FMU's DefaultExperiment proposes (starting at 0 s)."""
    terminals: tuple[Terminal, ...] = ()
    #: Parameter pairs that must be ordered (plain ``(lower, upper)`` tuples are taken as
    #: strict :class:`OrderedPair`\ s).
    ordered: tuple[OrderedPair, ...] = ()
    #: Index in ``x`` of the "inputs held" flag, or None. Before every internal step the FMU
    #: writes 0 there when the step is the first of a communication step (its inputs were set
    #: at a communication point) and 1 when it reuses the inputs of the internal step before it
    #: within the same communication step. ``step`` must return 0 there in ``x_next``, so a run
    #: of one internal step per row (:meth:`simulate`) sees every row as a communication point.
    held_input_flag: int | None = None
    branches: StepBranches | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "ordered", tuple(OrderedPair(*pair) for pair in self.ordered))
        sizes = {
            "u": (self.step.numel_in(1), len(self.inputs)),
            "p": (self.step.numel_in(2), len(self.parameters)),
            "y": (self.step.numel_out(1), len(self.outputs)),
        }
        for vector, (expected, listed) in sizes.items():
            if expected != listed:
                raise ValueError(
                    f"{self.identifier}: {vector} has {expected} entries but the variable table"
                    f" lists {listed}"
                )
        if not self.stop_time > 0:
            raise ValueError(f"{self.identifier}: stop_time must be positive")
        if self.init.numel_out(0) != self.step.numel_in(0):
            raise ValueError(f"{self.identifier}: init's x0 and step's x differ in size")
        if self.init.numel_out(1) != self.step.numel_in(3):
            raise ValueError(f"{self.identifier}: init's c and step's c differ in size")
        names = [v.name for v in self.variables]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.identifier}: duplicate variable names")
        numeric = {v.name for v in self.parameters if v.type != "Boolean"}
        for pair in self.ordered:
            unknown = [name for name in pair[:2] if name not in numeric]
            if unknown:
                raise ValueError(f"{self.identifier}: ordered pair {pair!r} must name two"
                                 f" numeric parameters ({', '.join(unknown)} is not one)")
        unordered = order_violations(self, {})
        if unordered:
            raise ValueError(f"{self.identifier}: the default parameters violate their order:"
                             f" {'; '.join(unordered)}")
        if self.held_input_flag is not None and not 0 <= self.held_input_flag < self.n_x:
            raise ValueError(f"{self.identifier}: held_input_flag {self.held_input_flag} is not"
                             f" an index of x (size {self.n_x})")
        if self.branches is not None:
            self._check_branches(self.branches)

    def _check_branches(self, branches: StepBranches) -> None:
        chooser = next((v for v in self.parameters if v.name == branches.parameter), None)
        if chooser is None or chooser.type != "Boolean" or chooser.variability != "fixed":
            raise ValueError(f"{self.identifier}: the step's branches must be chosen by a fixed"
                             f" Boolean parameter, not '{branches.parameter}'")
        for branch in branches.functions:
            sizes = [branch.numel_in(i) for i in range(branch.n_in())]
            if sizes != [self.step.numel_in(i) for i in range(4)] or branch.n_out() != 2 or (
                    [branch.numel_out(i) for i in range(2)]
                    != [self.step.numel_out(i) for i in range(2)]):
                raise ValueError(f"{self.identifier}: step branch {branch.name()} does not have"
                                 " the step's inputs and outputs")

    @property
    def variables(self) -> tuple[Variable, ...]:
        return self.parameters + self.inputs + self.outputs

    @property
    def n_x(self) -> int:
        return self.step.numel_in(0)

    @property
    def n_c(self) -> int:
        return self.step.numel_in(3)

    def default_parameters(self) -> np.ndarray:
        return np.array([v.start for v in self.parameters], dtype=float)

    def parameter_vector(self, overrides: dict[str, float] | None = None) -> np.ndarray:
        """The default ``p`` with named overrides (FMU names); unknown names are an error."""
        p = self.default_parameters()
        index = {v.name: i for i, v in enumerate(self.parameters)}
        for name, value in (overrides or {}).items():
            if name not in index:
                raise KeyError(f"{self.identifier}: no parameter named '{name}'")
            p[index[name]] = float(value)
        return p

    def simulate(self, u: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
        """Reference evaluation in Python: run ``step`` over the rows of ``u``; return ``y`` rows.

        This is CasADi's own evaluation of the same function the FMU's C is generated from. Each
        row is one internal step at its own communication point (the FMU driven with 5 ms
        steps); a longer communication step is the same rows repeated, except for what a model
        reads from its ``held_input_flag``.
        """
        p = self.default_parameters() if p is None else np.asarray(p, dtype=float)
        x0, c = self.init(p)
        u = np.atleast_2d(np.asarray(u, dtype=float))
        stepper = self.step.mapaccum(u.shape[0])
        _, y = stepper(x0, u.T, p, c)
        return np.asarray(y.full()).T


class ParameterOrderError(UserError):
    """Parameter values that violate an ordered pair of the unit (``StepModel.ordered``)."""


def order_violations(model: StepModel, values: Mapping[str, float]) -> list[str]:
    """One message per ordered pair of ``model`` that the parameters violate, where ``values``
    (FMU names) override the defaults; empty when every pair holds."""
    current = {v.name: float(v.start) for v in model.parameters}
    current.update({name: float(value) for name, value in values.items()})
    return [f"'{pair.low}' = {current[pair.low]:.17g} must be {pair.relation} '{pair.high}' ="
            f" {current[pair.high]:.17g}"
            for pair in model.ordered if not pair.holds(current[pair.low], current[pair.high])]


def check_parameter_order(model: StepModel, values: Mapping[str, float]) -> None:
    """Raise :class:`ParameterOrderError` naming every ordered pair of ``model`` that the
    defaults overridden by ``values`` violate (the check the FMU makes)."""
    problems = order_violations(model, values)
    if problems:
        raise ParameterOrderError(f"{model.identifier}: " + "; ".join(problems))
