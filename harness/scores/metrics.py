"""The metrics table of a run (harness/README.md, Scores; Benchmarks).

:func:`metrics_table` returns one row per score: ``group, metric, signal, value, unit,
description``. What a record cannot give (no force, no seat command, no events, no soil truth)
is skipped and named in :attr:`Scores.notes`. The run is read by :func:`harness.runs.read_run`;
everything here is a function of its signals and :class:`ScoreSettings`.

Analysed signals:

* *paper band* (1 Hz / 3 Hz, ``models.conditioning.offline``): q → q, dq, ddq; F low-passed by
  the same filter; tau1 and tau_ex1 from ``models.mechanics.decomposition.decompose`` on them —
  the signals of R; the machine's seat pitch acceleration ``alpha_machine`` = nine-point
  derivative of the conditioned ``omega_seat`` — the paper's similarity signal. Each record is
  extended by ``edge_pad_s`` (2 s) of odd reflection at both ends before the zero-phase filter
  and cut back after the derivatives, so the filter's ~1 s impulse response does not ring from
  the record's edges (on a repeated paper_cycle, R read from records that start at other poses
  of the same cycle moved by 3 % without it, by 0.2 % with it).
* *reference band* (10 Hz / 30 Hz): the machine's seat motion for the comfort and lumbar
  reference (q1 as the seat angle, ``omega_seat`` and its derivative), which keeps the base's
  rocking mode and the 4–5 Hz band that the paper band removes.
* *plant truth* (``true_q1``, ``true_dq1``, ``true_ddq1``, when the record has them): the
  machine's exact seat motion, scored as ``machine_truth``; ``true_ddq1_soil``: the seat
  pitch acceleration the soil caused (harness/README.md, Benchmarks), the reference of the
  feel scores.
* *as recorded*: the seat command (``seat_theta``, ``seat_omega``, ``seat_alpha``) and the
  FMU's ``alpha_total``/``alpha_imu``; the naive reproduction for the 4–5 Hz content is the
  nine-point derivative of the recorded ``omega_seat`` (the whole measured seat acceleration),
  taken on the record extended as above and cut back, so the one-sided stencils at the ends,
  which amplify the gyro's noise up to 28 times more than the central one, do not carry the
  band; for the W_e values and the lumbar proxy the reference-band machine motion replayed on
  the motion seat, its tilt as read and not washed out (``ratio_to_naive`` rows: a single
  run's load relative to reproducing everything; a benchmark compares with the naive design's
  own run instead).

Similarity pairs: ``tau_ex1~alpha_machine`` (the paper's Fig. 8), ``tau_ex1~seat_alpha``
(the paper's reading for a design) and ``true_ddq1_soil~seat_alpha`` (the design's feel:
the command's map against what the soil did, scored against every plant event; no design's own
selection is its reference).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import signal as sp_signal

from harness.runs import Run
from harness.scores import spectra
from harness.scores.feel import MAX_LAG_S, SETTLE_S, SoilFeel, feel_kept, soil_feel
from harness.scores.iso2631 import PITCH_COMFORT_FACTOR, pitch_vibration
from harness.scores.lumbar import (
    LumbarParameters,
    biodynamic_compression,
    cockpit_compression,
    lumbar_summary,
    machine_compression,
)
from harness.scores.similarity import (
    EVENT_TOLERANCE_S,
    PROFILE_BAND,
    PeakRule,
    Similarity,
    cwt_magnitudes,
    kernel_bank,
    normalised_magnitude,
    score_peaks,
    similarity_of_maps,
)
from harness.signals import finite_values, joint_columns
from models.conditioning.offline import (
    LowPass,
    condition,
    lowpass_design,
    lowpass_zero_phase,
    nine_point_derivative,
)
from models.conditioning.sizing import PAPER_PASS_HZ, PAPER_STOP_HZ
from models.mechanics.decomposition import decompose

COLUMNS = ["group", "metric", "signal", "value", "unit", "description"]
SEAT_COMMANDS = ("seat_alpha", "alpha_total", "alpha_imu")
#: The plant's truth column of what the soil did to the seat (harness/README.md, Benchmarks).
SOIL_TRUTH = "true_ddq1_soil"
#: Similarity pairs by name: (first signal, second signal) of :class:`Analysed`.
PAIRS = {
    "tau_ex1~alpha_machine": ("tau_ex1", "alpha_machine"),
    "tau_ex1~seat_alpha": ("tau_ex1", "seat_alpha"),
    f"{SOIL_TRUTH}~seat_alpha": (SOIL_TRUTH, "seat_alpha"),
}


@dataclass(frozen=True)
class ScoreSettings:
    """Every setting of the scores (SI units, Hz)."""

    pass_hz: float = PAPER_PASS_HZ
    stop_hz: float = PAPER_STOP_HZ
    reference_pass_hz: float = 10.0
    reference_stop_hz: float = 30.0
    edge_pad_s: float = 2.0
    ratio_band: tuple[float, float] = spectra.RATIO_BAND
    high_band: tuple[float, float] = spectra.HIGH_BAND
    resonance_band: tuple[float, float] = spectra.RESONANCE_BAND
    profile_band: tuple[float, float] = PROFILE_BAND
    event_tolerance_s: float = EVENT_TOLERANCE_S
    peak_rule: PeakRule = field(default_factory=PeakRule)
    settle_s: float = SETTLE_S
    max_lag_s: float = MAX_LAG_S
    comfort_factor: float = PITCH_COMFORT_FACTOR
    lumbar: LumbarParameters = field(default_factory=LumbarParameters)


@dataclass
class Analysed:
    """The analysed signals of a run (module notes); None where the record lacks them."""

    t: np.ndarray
    dt: float
    F: np.ndarray | None = None
    tau1: np.ndarray | None = None
    tau_ex1: np.ndarray | None = None
    alpha_machine: np.ndarray | None = None
    reference_motion: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    truth_motion: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    soil_truth: np.ndarray | None = None
    seat_command: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    naive_alpha: np.ndarray | None = None
    commands: dict[str, np.ndarray] = field(default_factory=dict)
    feel: dict[str, SoilFeel] = field(default_factory=dict)
    lumbar_cockpit: np.ndarray | None = None
    lumbar_machine: np.ndarray | None = None
    lumbar_truth: np.ndarray | None = None
    lumbar_bio_cockpit: np.ndarray | None = None
    lumbar_bio_machine: np.ndarray | None = None
    similarities: dict[str, Similarity] = field(default_factory=dict)

    def signal(self, name: str) -> np.ndarray | None:
        """An analysed signal by its similarity-pair name (:data:`PAIRS`)."""
        if name == "seat_alpha":
            return self.seat_command[2] if self.seat_command is not None else None
        if name == SOIL_TRUTH:
            return self.soil_truth
        return getattr(self, name)


@dataclass
class Scores:
    """The metrics table, what was skipped and why, and the signals behind them."""

    table: pd.DataFrame
    notes: list[str]
    analysed: Analysed


def _column(run: Run, name: str) -> np.ndarray | None:
    if name not in run.signals.columns:
        return None
    return finite_values(run.signals, [name], run.source)[:, 0]


def _odd_extension(x: np.ndarray, pad: int) -> np.ndarray:
    """``x`` (along axis 0) with ``pad`` samples of odd reflection about each end."""
    if pad <= 0:
        return x
    head = 2.0 * x[:1] - x[pad:0:-1]
    tail = 2.0 * x[-1:] - x[-2:-pad - 2:-1]
    return np.concatenate([head, x, tail], axis=0)


class _Edges:
    """Extend records before the zero-phase conditioning and cut them back (module notes)."""

    def __init__(self, n: int, h: float, pad_s: float) -> None:
        self.pad = max(0, min(round(pad_s / h), n - 1))

    def extend(self, x: np.ndarray) -> np.ndarray:
        return _odd_extension(np.asarray(x, dtype=float), self.pad)

    def cut(self, x: np.ndarray) -> np.ndarray:
        return x[self.pad: x.shape[0] - self.pad] if self.pad else x


def analysed_signals(run: Run, settings: ScoreSettings, notes: list[str]) -> Analysed:
    """Condition and decompose a run's signals (module notes)."""
    h, n = run.dt, run.machine.n
    out = Analysed(run.t, h)
    have = set(run.signals.columns)
    q_cols = joint_columns("q", n)
    source = run.source
    edges = _Edges(len(run.t), h, settings.edge_pad_s)
    paper = lowpass_design(settings.pass_hz, settings.stop_hz, fs=1.0 / h)
    if set(q_cols) <= have:
        q = edges.extend(finite_values(run.signals, q_cols, source))
        states = condition(q, h, settings.pass_hz, settings.stop_hz)
        if {"F_x", "F_y"} <= have:
            out.F = finite_values(run.signals, ["F_x", "F_y"], source)
            F = lowpass_zero_phase(edges.extend(out.F), paper)
        else:
            F = np.zeros_like(q[:, :2])
            notes.append("no F_x/F_y columns: tau_ex1 is zero, R and the similarity skipped")
        dec = decompose(run.machine, states.value, states.rate, states.acceleration, F)
        out.tau1, out.tau_ex1 = edges.cut(dec.tau[:, 0]), edges.cut(dec.tau_ex[:, 0])
    else:
        notes.append(f"no joint angles {q_cols[0]}..{q_cols[-1]}: no torque decomposition")
    omega = _column(run, "omega_seat")
    if omega is not None:
        wide = edges.extend(omega)
        out.alpha_machine = edges.cut(nine_point_derivative(lowpass_zero_phase(wide, paper), h))
        out.naive_alpha = edges.cut(nine_point_derivative(wide, h))
        ref = lowpass_design(settings.reference_pass_hz, settings.reference_stop_hz, fs=1.0 / h)
        omega_ref = lowpass_zero_phase(wide, ref)
        q1 = _column(run, "q1")
        theta_ref = (edges.cut(lowpass_zero_phase(edges.extend(q1), ref)) if q1 is not None
                     else np.zeros_like(omega))
        out.reference_motion = (theta_ref, edges.cut(omega_ref),
                                edges.cut(nine_point_derivative(omega_ref, h)))
    else:
        notes.append("no omega_seat column: no machine seat acceleration")
    truth = [_column(run, c) for c in ("true_q1", "true_dq1", "true_ddq1")]
    if all(c is not None for c in truth):
        out.truth_motion = (truth[0], truth[1], truth[2])
    out.soil_truth = _column(run, SOIL_TRUTH)
    if out.soil_truth is None:
        notes.append(f"no {SOIL_TRUTH} column (a recorded log, or a plant run without the"
                     " counterfactual twin): the soil-feel scores are skipped")
    command = [_column(run, c) for c in ("seat_theta", "seat_omega", "seat_alpha")]
    if all(c is not None for c in command):
        out.seat_command = (command[0], command[1], command[2])
    else:
        notes.append("no seat command (seat_theta, seat_omega, seat_alpha): cockpit scores skipped")
    for name in SEAT_COMMANDS:
        values = _column(run, name)
        if values is not None:
            out.commands[name] = values
    return out


def _row(group: str, metric: str, signal: str, value: float, unit: str, text: str) -> dict:
    return dict(group=group, metric=metric, signal=signal, value=float(value), unit=unit,
                description=text)


def _spectral_rows(a: Analysed, s: ScoreSettings) -> list[dict]:
    dt, ex, tau = a.dt, a.tau_ex1, a.tau1
    lo, hi = s.ratio_band
    band = f"{lo:g}–{hi:g} Hz"
    r_lo, r_hi = s.resonance_band
    readings = spectra.band_ratio_readings(ex, tau, dt, s.ratio_band)
    texts = {
        "R": f"band ratio over {band}: single-sided amplitude, DC kept (the headline)",
        "R_mean_removed": f"band ratio over {band}, both signals mean-removed",
        "R_raw": f"band ratio over {band}, plain |FFT| with DC kept",
    }
    design = lowpass_design(s.pass_hz, s.stop_hz, fs=1.0 / dt)
    attenuation = conditioning_attenuation_db(design, 0.5 * (r_lo + r_hi))
    rows = [_row("spectra", name, "tau_ex1/tau1", value, "-", texts[name])
            for name, value in readings.items()]
    rows += [
        _row("spectra", "R_band", "tau_ex1/tau1",
             spectra.windowed_band_ratio(ex, tau, dt, s.high_band), "-",
             f"band ratio over {s.high_band[0]:g}–{s.high_band[1]:g} Hz, detrended and"
             " Hann-windowed signals"),
        _row("spectra", "R_resonance_removed", "tau1",
             spectra.band_removed_ratio(tau, dt, s.ratio_band, s.resonance_band), "-",
             f"tau1 with its {r_lo:g}–{r_hi:g} Hz bins removed vs tau1, over {band} (the"
             f" conditioning already attenuates {r_lo:g}–{r_hi:g} Hz by {attenuation:.0f} dB)"),
        _row("spectra", "R_vs_resonance_removed", "tau_ex1/tau1",
             spectra.ratio_to_band_removed(ex, tau, dt, s.ratio_band, s.resonance_band), "-",
             f"tau_ex1 vs tau1 with its {r_lo:g}–{r_hi:g} Hz bins removed, over {band}"),
        _row("spectra", "conditioning_attenuation", "tau1", attenuation, "dB",
             f"attenuation of the {s.pass_hz:g} Hz / {s.stop_hz:g} Hz forward-backward"
             f" conditioning at {0.5 * (r_lo + r_hi):g} Hz"),
    ]
    return rows


def conditioning_attenuation_db(design: LowPass, f_hz: float) -> float:
    """Attenuation (dB, positive) of the forward-backward low-pass ``design`` at ``f_hz``."""
    _, h = sp_signal.sosfreqz(design.sos, worN=[f_hz], fs=design.fs)
    return float(-20.0 * np.log10(np.abs(h[0]) ** 2))


def _content_rows(a: Analysed, s: ScoreSettings) -> list[dict]:
    rows = []
    signals = dict(a.commands)
    if a.naive_alpha is not None:
        signals["naive"] = a.naive_alpha
    lo, hi = s.resonance_band
    for name, x in signals.items():
        content = spectra.band_content(x, a.dt, s.resonance_band, s.ratio_band)
        rows += [
            _row("resonance", "band_sum", name, content.band_sum, "rad/s²",
                 f"Σ A over {lo:g}–{hi:g} Hz (single-sided amplitude, mean removed)"),
            _row("resonance", "band_share", name, content.share, "-",
                 f"share of the {s.ratio_band[0]:g}–{s.ratio_band[1]:g} Hz sum"),
        ]
        if a.naive_alpha is not None:
            rows.append(_row("resonance", "ratio_to_naive", name,
                             spectra.content_ratio(x, a.naive_alpha, a.dt, s.resonance_band), "-",
                             f"{lo:g}–{hi:g} Hz sum relative to the naive reproduction's"))
    return rows


def _iso_rows(a: Analysed, s: ScoreSettings) -> list[dict]:
    rows = []
    signals = {}
    if a.seat_command is not None:
        signals["seat_alpha"] = a.seat_command[2]
    if a.reference_motion is not None:
        signals["machine"] = a.reference_motion[2]
    if a.truth_motion is not None:
        signals["machine_truth"] = a.truth_motion[2]
    values = {}
    for name, alpha in signals.items():
        v = values[name] = pitch_vibration(alpha, 1.0 / a.dt, s.comfort_factor)
        rows += [
            _row("iso2631", "We_rms", name, v.rms, "rad/s²", "W_e-weighted r.m.s."),
            _row("iso2631", "We_vdv", name, v.vdv, "rad/s^1.75", "W_e-weighted VDV"),
            _row("iso2631", "We_mtvv", name, v.mtvv, "rad/s²", "W_e-weighted MTVV (1 s)"),
            _row("iso2631", "crest_factor", name, v.crest_factor, "-", "peak / r.m.s."),
            _row("iso2631", "comfort_rms", name, v.rms_comfort, "m/s²",
                 f"r.m.s. × {s.comfort_factor:g} m/rad (pitch comfort factor)"),
            _row("iso2631", "comfort_vdv", name, v.vdv_comfort, "m/s^1.75",
                 f"VDV × {s.comfort_factor:g} m/rad"),
        ]
    if {"seat_alpha", "machine"} <= set(values) and values["machine"].rms > 0.0:
        command, naive = values["seat_alpha"], values["machine"]
        rows += [
            _row("iso2631", "rms_ratio_to_naive", "seat_alpha", command.rms / naive.rms, "-",
                 "W_e r.m.s. relative to the machine's seat motion replayed"),
            _row("iso2631", "vdv_ratio_to_naive", "seat_alpha", command.vdv / naive.vdv, "-",
                 "W_e VDV relative to the machine's seat motion replayed"),
        ]
    return rows


def _feel_rows(a: Analysed, s: ScoreSettings, notes: list[str]) -> list[dict]:
    if a.soil_truth is None:
        return []
    if not np.any(a.soil_truth[a.t > s.settle_s]):
        notes.append(f"{SOIL_TRUTH} is zero after {s.settle_s:g} s (the bucket never touched"
                     " soil): no soil feel to keep, the feel scores are undefined")
    rows = []
    window = f"lags 0–{s.max_lag_s:g} s, t > {s.settle_s:g} s"
    for name, x in a.commands.items():
        feel = soil_feel(x, a.soil_truth, a.t, settle_s=s.settle_s, max_lag_s=s.max_lag_s)
        a.feel[name] = feel
        rows += [
            _row("feel", "soil_correlation", name, feel.correlation, "-",
                 f"max Pearson correlation of {name}(t + lag) with {SOIL_TRUTH}(t), {window}"),
            _row("feel", "soil_lag", name, feel.lag, "s", "lag of that maximum"),
            _row("feel", "soil_gain", name, feel.gain, "-",
                 f"least-squares gain of {name}(t + lag) on {SOIL_TRUTH}(t) at that lag"),
            _row("feel", "soil_antiphase", name, feel.antiphase, "-",
                 f"strongest anti-correlation of {name}(t + l) with {SOIL_TRUTH}(t) at the"
                 " lags l up to that lag"),
            _row("feel", "kept", name,
                 feel_kept(feel.correlation, feel.lag, feel.gain, feel.antiphase,
                           s.max_lag_s), "-",
                 "(correlation − anti-phase) × (1 − lag/max lag) × min(gain, 1/gain): the"
                 " ranking's feel"),
        ]
    return rows


def _similarity_rows(a: Analysed, events: pd.DataFrame, s: ScoreSettings,
                     notes: list[str]) -> list[dict]:
    pairs = {}
    for name, (first, second) in PAIRS.items():
        x, y = a.signal(first), a.signal(second)
        if x is None or y is None:
            continue
        if not np.any(x) or not np.any(y):
            notes.append(f"similarity {name} skipped: {first if not np.any(x) else second} is"
                         " zero throughout")
            continue
        pairs[name] = (first, second)
    if not pairs:
        notes.append("similarity skipped: needs tau_ex1 or the soil truth, and a seat"
                     " acceleration")
        return []
    names = list(dict.fromkeys(n for pair in pairs.values() for n in pair))
    bank = kernel_bank(a.t.size, sampling_period=a.dt)
    W = cwt_magnitudes(np.vstack([a.signal(n) for n in names]), bank)
    maps: dict[str, np.ndarray] = {}
    intervals = list(zip(events["t_start"], events["t_end"], strict=True))
    if not intervals:
        notes.append("no events: similarity peaks are not scored")
    rows = []
    tol = f"±{s.event_tolerance_s:g} s"
    for name, (first, second) in pairs.items():
        try:
            for n in (first, second):
                if n not in maps:
                    maps[n] = normalised_magnitude(W[names.index(n)])
            sim = similarity_of_maps(maps[first], maps[second], bank, s.profile_band,
                                     rule=s.peak_rule)
        except ValueError as exc:
            notes.append(f"similarity {name} skipped: {exc}")
            continue
        a.similarities[name] = sim
        score = score_peaks(a.t[sim.peaks], intervals, s.event_tolerance_s)
        rows += [
            _row("similarity", "peaks", name, score.n_peaks, "-", "similarity-profile peaks"),
            _row("similarity", "events", name, score.n_events, "-", "ground-truth events"),
            _row("similarity", "precision", name, score.precision, "-",
                 f"peaks matching an event within {tol}"),
            _row("similarity", "recall", name, score.recall, "-",
                 f"events matched by a peak within {tol}"),
            _row("similarity", "f1", name, score.f1, "-", "harmonic mean of the two"),
        ]
    return rows


def _lumbar_rows(a: Analysed, run: Run, s: ScoreSettings) -> list[dict]:
    fs, seat = 1.0 / a.dt, run.machine.seat.point
    p = s.lumbar
    if a.seat_command is not None:
        a.lumbar_cockpit = cockpit_compression(*a.seat_command, p)
        a.lumbar_bio_cockpit = biodynamic_compression(*a.seat_command, p.cockpit_offset, fs, p)
    naive: dict[str, np.ndarray] = {}
    if a.reference_motion is not None:
        a.lumbar_machine = machine_compression(*a.reference_motion, seat, p)
        a.lumbar_bio_machine = biodynamic_compression(*a.reference_motion, seat, fs, p)
        naive["lumbar"] = cockpit_compression(*a.reference_motion, p)
        naive["lumbar_bio"] = biodynamic_compression(*a.reference_motion, p.cockpit_offset, fs, p)
    if a.truth_motion is not None:
        a.lumbar_truth = machine_compression(*a.truth_motion, seat, p)
    models = (
        ("lumbar", "quasi-static trunk", (("cockpit", a.lumbar_cockpit),
                                          ("machine", a.lumbar_machine),
                                          ("machine_truth", a.lumbar_truth))),
        ("lumbar_bio", f"biodynamic trunk ({p.trunk_frequency_hz:g} Hz,"
                       f" ζ = {p.trunk_damping_ratio:g})",
         (("cockpit", a.lumbar_bio_cockpit), ("machine", a.lumbar_bio_machine))),
    )
    rows = []
    for group, model, series in models:
        for name, C in series:
            if C is None:
                continue
            summary = lumbar_summary(C, p)
            rows += [
                _row(group, "static", name, summary.static, "N",
                     "L5/S1 compression, motionless level seat"),
                _row(group, "peak", name, summary.peak, "N",
                     f"peak L5/S1 compression, {model}"),
                _row(group, "rms_fluctuation", name, summary.rms_fluctuation, "N",
                     f"r.m.s. about the static value, {model}"),
                _row(group, "limit_share", name, summary.limit_share, "-",
                     f"peak / NIOSH action limit {p.action_limit:g} N"),
            ]
            if name == "cockpit" and group in naive:
                reference = lumbar_summary(naive[group], p).rms_fluctuation
                if reference > 0.0:
                    rows.append(_row(group, "ratio_to_naive", name,
                                     summary.rms_fluctuation / reference, "-",
                                     "r.m.s. fluctuation relative to the machine's seat motion"
                                     " replayed in the cockpit"))
    return rows


def score_run(run: Run, settings: ScoreSettings | None = None) -> Scores:
    """Every score of a run (harness/README.md, Scores; Benchmarks) as a table, with the notes
    on what was skipped."""
    s = settings or ScoreSettings()
    notes: list[str] = []
    a = analysed_signals(run, s, notes)
    rows: list[dict] = []
    if a.tau1 is not None and a.tau_ex1 is not None and np.any(a.tau_ex1):
        rows += _spectral_rows(a, s)
    else:
        notes.append("band ratios skipped: need tau1 and a non-zero tau_ex1")
    rows += _content_rows(a, s)
    rows += _iso_rows(a, s)
    rows += _feel_rows(a, s, notes)
    rows += _similarity_rows(a, run.events, s, notes)
    rows += _lumbar_rows(a, run, s)
    return Scores(pd.DataFrame(rows, columns=COLUMNS), notes, a)


def metrics_table(run: Run, settings: ScoreSettings | None = None) -> pd.DataFrame:
    """The whole metrics table of a run (module notes)."""
    return score_run(run, settings).table
