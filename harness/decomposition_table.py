"""The decomposition of a signal table as a table (the ``decompose`` command's content).

Columns (models/README.md §3; signal names as in harness/README.md): ``t``; the states used
``q{k}``, ``dq{k}``, ``ddq{k}``, ``F_x``, ``F_y``; ``tau{k}``, ``tau_ex{k}``; partial torques
``T_{k}_{i}``; exact static terms ``G_{k}_{i}``; motion-propagation components
``P_{k}_{i}_{s}_{m}`` (m = 2 acceleration, 1 velocity, 0 the paper's linearised static term);
the linearisation's residual ``P0res_{k}_{i} = G_{k}_{i} − Σ_s P_{k}_{i}_{s}_0``; joint 1's
driving sources ``d_ext``, ``d_{j}_grav``, ``d_{j}_vel``, ``d_{j}_acc`` and their sum ``d``
(= tau1 − M_11·ddq1); ``M_1_1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from harness.signals import (
    SignalFileError,
    finite_values,
    joint_columns,
    refuse_extra_joints,
    require_columns,
    uniform_period,
)
from models.conditioning.offline import (
    condition,
    lowpass_design,
    lowpass_zero_phase,
)
from models.conditioning.sizing import PAPER_PASS_HZ, PAPER_STOP_HZ
from models.machine import Machine
from models.mechanics.decomposition import Decomposition, decompose


@dataclass(frozen=True)
class MachineStates:
    """The states the decomposition is evaluated on, (N, n) each, and the force (N, 2)."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    F: np.ndarray
    conditioned: bool


def machine_states(
    machine: Machine,
    signals: pd.DataFrame,
    source: str = "<signals>",
    pass_hz: float = PAPER_PASS_HZ,
    stop_hz: float = PAPER_STOP_HZ,
) -> MachineStates:
    """States from a signal table.

    When the table has ``dq{k}`` and ``ddq{k}`` columns they are used as given. Otherwise the
    paper's offline conditioning is applied: ``q`` and ``F`` low-passed forward-backward, ``dq``
    and ``ddq`` by the nine-point difference of the smoothed ``q`` (models/README.md §4).
    """
    n = machine.n
    q_cols = joint_columns("q", n)
    require_columns(signals, ["t", *q_cols], source)
    refuse_extra_joints(signals, n, source)
    t = finite_values(signals, ["t"], source)[:, 0]
    q = finite_values(signals, q_cols, source)
    if {"F_x", "F_y"} & set(signals.columns):
        require_columns(signals, ["F_x", "F_y"], source)
        F = finite_values(signals, ["F_x", "F_y"], source)
    else:
        F = np.zeros((len(signals), 2))
    dq_cols, ddq_cols = joint_columns("dq", n), joint_columns("ddq", n)
    have = set(signals.columns)
    if set(dq_cols) <= have and set(ddq_cols) <= have:
        return MachineStates(
            t, q, finite_values(signals, dq_cols, source),
            finite_values(signals, ddq_cols, source), F, conditioned=False,
        )
    h = uniform_period(t, source)
    if len(t) < 16:
        raise SignalFileError(f"{source}: need at least 16 samples to condition the joint"
                              f" angles (or give dq and ddq columns), got {len(t)}")
    states = condition(q, h, pass_hz, stop_hz)
    design = lowpass_design(pass_hz, stop_hz, fs=1.0 / h)
    return MachineStates(
        t, states.value, states.rate, states.acceleration,
        lowpass_zero_phase(F, design), conditioned=True,
    )


def decomposition_columns(n: int) -> list[str]:
    """Every output column name, in the table's order (without ``t`` and the states)."""
    idx = range(1, n + 1)
    cols = joint_columns("tau", n) + joint_columns("tau_ex", n)
    cols += [f"T_{k}_{i}" for k in idx for i in idx]
    cols += [f"G_{k}_{i}" for k in idx for i in idx]
    cols += [f"P_{k}_{i}_{s}_{m}" for k in idx for i in idx for s in idx for m in (2, 1, 0)]
    cols += [f"P0res_{k}_{i}" for k in idx for i in idx]
    return cols


def decomposition_frame(machine: Machine, states: MachineStates) -> pd.DataFrame:
    """The decomposition of ``states`` as a DataFrame (column layout in the module docstring)."""
    n = machine.n
    d: Decomposition = decompose(machine, states.q, states.dq, states.ddq, states.F)
    blocks: dict[str, np.ndarray] = {"t": states.t}
    for prefix, arr in (("q", states.q), ("dq", states.dq), ("ddq", states.ddq)):
        for k in range(n):
            blocks[f"{prefix}{k + 1}"] = arr[:, k]
    blocks["F_x"], blocks["F_y"] = states.F[:, 0], states.F[:, 1]
    for k in range(n):
        blocks[f"tau{k + 1}"] = d.tau[:, k]
    for k in range(n):
        blocks[f"tau_ex{k + 1}"] = d.tau_ex[:, k]
    for name, arr in (("T", d.T), ("G", d.G)):
        for k in range(n):
            for i in range(n):
                blocks[f"{name}_{k + 1}_{i + 1}"] = arr[:, k, i]
    for k in range(n):
        for i in range(n):
            for s in range(n):
                for m in (2, 1, 0):
                    blocks[f"P_{k + 1}_{i + 1}_{s + 1}_{m}"] = d.P[:, k, i, s, m]
    for k in range(n):
        for i in range(n):
            blocks[f"P0res_{k + 1}_{i + 1}"] = d.P0_residual[:, k, i]
    for j, name in enumerate(d.source_names):
        blocks[name] = d.sources[:, j]
    blocks["d"] = d.sources.sum(axis=1)
    blocks["M_1_1"] = d.M[:, 0, 0]
    return pd.DataFrame(blocks)


def decomposition_table(
    machine: Machine,
    signals: pd.DataFrame,
    source: str = "<signals>",
    pass_hz: float = PAPER_PASS_HZ,
    stop_hz: float = PAPER_STOP_HZ,
) -> pd.DataFrame:
    """Decompose a signal table: states (conditioned when derivatives are absent), then
    :func:`decomposition_frame`."""
    return decomposition_frame(machine, machine_states(machine, signals, source, pass_hz, stop_hz))
