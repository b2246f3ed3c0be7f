"""Comparisons of signal tables and look-ups in metric tables, for the harness tests."""

from __future__ import annotations

import numpy as np
import pandas as pd


def assert_signals_close(expected: pd.DataFrame, actual: pd.DataFrame,
                         columns: list[str] | None = None, tol: float = 1e-9) -> None:
    """The same columns (all of them unless ``columns``), each equal within ``tol`` of its
    largest magnitude in ``expected`` (or of 1, if smaller)."""
    if columns is None:
        assert list(actual.columns) == list(expected.columns)
        columns = list(expected.columns)
    for column in columns:
        a = expected[column].to_numpy(dtype=float)
        b = actual[column].to_numpy(dtype=float)
        assert np.max(np.abs(a - b)) <= tol * max(1.0, float(np.max(np.abs(a)))), column


def metric_value(table: pd.DataFrame, group: str, metric: str, signal: str) -> float:
    """The one value of a metrics table (``group``, ``metric``, ``signal``, ``value``)."""
    hit = table[(table.group == group) & (table.metric == metric) & (table.signal == signal)]
    assert len(hit) == 1, (group, metric, signal)
    return float(hit.value.iloc[0])
