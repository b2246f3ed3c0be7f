"""The paper-style report of a run directory: ``report.md``, ``report.html``, ``metrics.csv``,
``study.csv`` (the study's values beside this run's, :mod:`harness.report.study`) and PNG
figures (harness/README.md, Scores; paper Figs. 3–8).

Figures (in ``figures/``, referenced relatively): bucket force components with the excavation
periods shaded (Fig. 3), tau1 and tau_ex1 over time (Fig. 4) and their amplitude spectra
(Fig. 5), the seat pitch-acceleration spectrum (Fig. 7), the lumbar-load proxy, cockpit vs
machine, quasi-static and biodynamic (Fig. 6), the seat command next to the soil-caused seat
acceleration ``true_ddq1_soil`` with its feel scores (harness/README.md, Benchmarks), and per
similarity pair the normalised CWT maps, their product S with the events and the cone of
influence marked, and S's 0–6 Hz profile (log scale: peaks count against their own
neighbourhood) with the detected peaks (Fig. 8). The report is written whole into a temporary
folder beside its destination and renamed into place (:func:`harness.publish.publish_folder`);
it replaces only a report folder written earlier (:func:`check_report_destination`).
"""

from __future__ import annotations

import html
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from harness.publish import (
    check_owned_folder,
    format_value,
    html_table,
    mark_folder,
    markdown_table,
    png_bytes,
    publish_folder,
    write_atomic,
)
from harness.report.study import STUDY_COLUMNS, plant_readings, study_rows
from harness.runs import Run, read_run
from harness.scores import spectra
from harness.scores.metrics import Scores, ScoreSettings, score_run
from harness.scores.similarity import Similarity, coi_half_width
from models.conditioning.offline import lowpass_design, lowpass_zero_phase

EVENT_STYLE = {"ground_contact": ("#d62728", "ground contact"), "dump": ("#1f77b4", "dump")}
FREQ_MAX_PLOT = 10.0
#: Events a map marks with start/end lines; more (a long record) are drawn as a strip of
#: bars along the map's top edge instead, which stays readable at any count.
MAX_EVENT_LINES = 12


def _shade_events(ax: Axes, events: pd.DataFrame, labels: bool = True) -> None:
    seen: set[str] = set()
    for kind, start, end in events[["kind", "t_start", "t_end"]].itertuples(index=False):
        colour, text = EVENT_STYLE.get(kind, ("#7f7f7f", kind))
        label = text if labels and kind not in seen else None
        seen.add(kind)
        ax.axvspan(start, end, color=colour, alpha=0.15, lw=0, label=label)


def _time_axes(ax: Axes, ylabel: str) -> None:
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.margins(x=0)


def figure_bucket_force(run: Run, scores: Scores) -> Figure | None:
    """Paper Fig. 3: F_x and F_y on the bucket, excavation periods shaded."""
    a = scores.analysed
    if a.F is None:
        return None
    fig = Figure(figsize=(10, 5.2), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    design = lowpass_design(ScoreSettings().pass_hz, ScoreSettings().stop_hz, fs=1.0 / a.dt)
    smooth = lowpass_zero_phase(a.F, design)
    for ax, k, name in zip(axes, (0, 1), ("horizontal $F_x$", "vertical $F_y$"), strict=True):
        ax.plot(a.t, a.F[:, k] / 1e3, color="0.7", lw=0.8, label="recorded")
        ax.plot(a.t, smooth[:, k] / 1e3, color="k", lw=1.3, label="conditioned (1 Hz)")
        _shade_events(ax, run.events)
        _time_axes(ax, f"{name} (kN)")
    axes[0].set_title("Force on the bucket tip (sagittal plane, world frame)")
    axes[0].legend(loc="upper right", fontsize=8, ncol=4)
    axes[1].set_xlabel("time (s)")
    return fig


def figure_torques(run: Run, scores: Scores, paper_sign: bool = False) -> Figure | None:
    """Paper Fig. 4: tau1 and its external-force component tau_ex1 over time.

    ``paper_sign`` draws them clockwise-positive, as the paper counts torques (models/README.md §1).
    """
    a = scores.analysed
    if a.tau1 is None or a.tau_ex1 is None:
        return None
    sign = -1.0 if paper_sign else 1.0
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(a.t, sign * a.tau1 / 1e3, color="k", lw=1.2,
            label=r"$\tau_1$ (joint 1, base pitch)")
    ax.plot(a.t, sign * a.tau_ex1 / 1e3, color="#d62728", lw=1.2,
            label=r"$\tau_{1ex}$ (bucket force's moment)")
    _shade_events(ax, run.events)
    _time_axes(ax, "torque (kN·m, clockwise +: the paper's sign)" if paper_sign
               else "torque (kN·m, counter-clockwise +)")
    ax.set_xlabel("time (s)")
    ax.set_title(r"Joint-1 torque and its external-force term (conditioned 1 Hz / 3 Hz)")
    ax.legend(loc="best", fontsize=8)
    return fig


def _mark_bands(ax: Axes, settings: ScoreSettings) -> None:
    ax.axvspan(*settings.high_band, color="#ff7f0e", alpha=0.12, lw=0, label="2–3 Hz")
    ax.axvspan(*settings.resonance_band, color="#9467bd", alpha=0.12, lw=0,
               label="4–5 Hz (human resonance)")
    ax.axvline(settings.ratio_band[1], color="0.4", ls=":", lw=1, label="R band edge (6 Hz)")


def figure_torque_spectra(run: Run, scores: Scores) -> Figure | None:
    """Paper Fig. 5: amplitude spectra of tau1 and tau_ex1 (mean removed), 0–10 Hz."""
    a = scores.analysed
    if a.tau1 is None or a.tau_ex1 is None:
        return None
    s = ScoreSettings()
    fig = Figure(figsize=(10, 5.6), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for ax, log in zip(axes, (False, True), strict=True):
        curves = ((a.tau1, "k", r"$\tau_1$"), (a.tau_ex1, "#d62728", r"$\tau_{1ex}$"))
        for x, colour, label in curves:
            sp = spectra.amplitude_spectrum(x, a.dt, remove_mean=True, scaling="amplitude")
            keep = sp.f <= FREQ_MAX_PLOT
            ax.plot(sp.f[keep], sp.A[keep] / 1e3, color=colour, lw=1.1, label=label)
        _mark_bands(ax, s)
        ax.grid(True, alpha=0.3, which="both")
        ax.set_ylabel("amplitude (kN·m)" + (", log" if log else ""))
        if log:
            ax.set_yscale("log")
            top = max(line.get_ydata().max() for line in ax.get_lines()[:2])
            ax.set_ylim(top * 1e-6, top * 3)
    axes[0].set_xlim(0, FREQ_MAX_PLOT)
    axes[0].set_title("Amplitude spectra of the joint-1 torques (whole record, mean removed)")
    axes[0].legend(fontsize=8, ncol=5, loc="upper right")
    axes[1].set_xlabel("frequency (Hz)")
    return fig


def figure_seat_spectrum(run: Run, scores: Scores) -> Figure | None:
    """Paper Fig. 7: spectrum of the seat pitch acceleration (machine and seat command)."""
    a = scores.analysed
    curves = []
    if a.alpha_machine is not None:
        curves.append((a.alpha_machine, "k", "machine, conditioned 1 Hz/3 Hz (paper)"))
    if a.reference_motion is not None:
        curves.append((a.reference_motion[2], "0.55", "machine, 10 Hz reference band"))
    if a.seat_command is not None:
        curves.append((a.seat_command[2], "#2ca02c", "seat command (seat_alpha)"))
    if not curves:
        return None
    fig = Figure(figsize=(10, 4.4), layout="constrained")
    ax = fig.subplots()
    for x, colour, label in curves:
        sp = spectra.amplitude_spectrum(x, a.dt, remove_mean=True, scaling="amplitude")
        keep = (sp.f <= FREQ_MAX_PLOT) & (sp.f > 0)
        ax.plot(sp.f[keep], sp.A[keep], color=colour, lw=1.1, label=label)
    _mark_bands(ax, ScoreSettings())
    ax.set_yscale("log")
    ax.set_xlim(0, FREQ_MAX_PLOT)
    ax.grid(True, alpha=0.3, which="both")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("amplitude (rad/s², log)")
    ax.set_title("Seat pitch-acceleration spectrum")
    ax.legend(fontsize=8, loc="upper right")
    return fig


def figure_lumbar(run: Run, scores: Scores) -> Figure | None:
    """Paper Fig. 6 (stand-in): L5/S1 compression, remote cockpit vs real machine."""
    a = scores.analysed
    if a.lumbar_cockpit is None and a.lumbar_machine is None:
        return None
    s = ScoreSettings().lumbar
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax = fig.subplots()
    if a.lumbar_machine is not None:
        ax.plot(a.t, a.lumbar_machine, color="k", lw=1.0, label="real machine (reference)")
    if a.lumbar_truth is not None:
        ax.plot(a.t, a.lumbar_truth, color="#ff7f0e", lw=0.9, ls="--", zorder=3,
                label="real machine, plant truth")
    if a.lumbar_cockpit is not None:
        ax.plot(a.t, a.lumbar_cockpit, color="#2ca02c", lw=1.0, label="remote cockpit (command)")
    if a.lumbar_bio_cockpit is not None:
        ax.plot(a.t, a.lumbar_bio_cockpit, color="#9467bd", lw=0.9,
                label=f"remote cockpit, biodynamic trunk ({s.trunk_frequency_hz:g} Hz)")
    static = [r for r in scores.table.itertuples() if r.metric == "static"]
    if static:
        ax.axhline(static[0].value, color="0.4", ls="--", lw=1, label="static (level seat)")
    _shade_events(ax, run.events)
    _time_axes(ax, "L5/S1 compression (N)")
    ax.set_xlabel("time (s)")
    ax.set_title(f"Lumbar-load proxy (NIOSH action limit {s.action_limit / 1e3:g} kN)")
    ax.legend(fontsize=8, loc="upper right", ncol=3)
    return fig


def figure_soil_feel(run: Run, scores: Scores) -> Figure | None:
    """The seat command next to the seat acceleration the soil caused (harness/README.md,
    Benchmarks), the command also drawn shifted back by its soil lag."""
    a = scores.analysed
    if a.soil_truth is None or a.seat_command is None:
        return None
    feel = a.feel.get("seat_alpha")
    fig = Figure(figsize=(10, 4.6), layout="constrained")
    ax = fig.subplots()
    ax.plot(a.t, a.soil_truth, color="k", lw=1.0, label="machine: soil-caused (true_ddq1_soil)")
    ax.plot(a.t, a.seat_command[2], color="#2ca02c", lw=0.9, label="seat command (seat_alpha)")
    title = "Seat command and the seat acceleration the soil caused"
    if feel is not None and np.isfinite(feel.correlation):
        shift = round(feel.lag / a.dt)
        ax.plot(a.t[: a.t.size - shift], a.seat_command[2][shift:], color="#ff7f0e", lw=0.7,
                ls="--", label=f"seat command, {feel.lag:.3f} s earlier")
        title += (f": correlation {feel.correlation:.3f} at lag {feel.lag:.3f} s,"
                  f" gain {feel.gain:.3f}")
    _shade_events(ax, run.events)
    _time_axes(ax, "pitch acceleration (rad/s²)")
    ax.set_xlabel("time (s)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    return fig


def _plot_map(ax: Axes, fig: Figure, sim: Similarity, values: np.ndarray, title: str,
              events: pd.DataFrame, dt: float) -> None:
    rows = sim.frequencies <= 25.0
    step = max(1, values.shape[1] // 1500)
    t = sim.t[::step]
    mesh = ax.pcolormesh(t, sim.frequencies[rows], values[rows][:, ::step], shading="auto",
                         cmap="viridis", vmin=0.0, vmax=max(float(values.max()), 1e-12),
                         rasterized=True)
    fig.colorbar(mesh, ax=ax, pad=0.01, label="normalised")
    ax.set_yscale("log")
    ticks = [t for t in (0.2, 0.5, 1, 2, 3, 6, 10, 20) if sim.frequencies[rows].min() <= t]
    ax.set_yticks(ticks, [f"{t:g}" for t in ticks])
    ax.minorticks_off()
    half = coi_half_width(np.array([1.0]), dt=dt)[0]
    scales = 1.0 / (sim.frequencies[rows] * dt)
    edge = half * scales
    T = sim.t[-1]
    f = sim.frequencies[rows]
    ax.fill_betweenx(f, 0, np.minimum(edge, T / 2), color="white", alpha=0.35, lw=0,
                     hatch="//", label="cone of influence")
    ax.fill_betweenx(f, np.maximum(T - edge, T / 2), T, color="white", alpha=0.35, lw=0,
                     hatch="//")
    ax.axhline(6.0, color="w", ls=":", lw=1)
    for kind, start, end in events[["kind", "t_start", "t_end"]].itertuples(index=False):
        colour = EVENT_STYLE.get(kind, ("#7f7f7f", kind))[0]
        if len(events) > MAX_EVENT_LINES:
            ax.axvspan(start, end, ymin=0.94, ymax=1.0, color=colour, lw=0)
            continue
        for x in (start, end):
            ax.axvline(x, color=colour, lw=1.2)
    ax.set_ylabel("frequency (Hz)")
    ax.set_title(title, fontsize=10)
    ax.set_xlim(sim.t[0], sim.t[-1])


def figure_similarity(run: Run, scores: Scores, name: str) -> Figure:
    """Paper Fig. 8: |W'| of each signal, S with events and the cone of influence, S's
    0–6 Hz profile with the detected peaks."""
    sim = scores.analysed.similarities[name]
    first, second = name.split("~")
    fig = Figure(figsize=(10, 10), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True, height_ratios=(1, 1, 1, 0.8))
    dt = scores.analysed.dt
    _plot_map(axes[0], fig, sim, sim.Wa, f"|W'| of {first} (Eq. 32)", run.events, dt)
    _plot_map(axes[1], fig, sim, sim.Wb, f"|W'| of {second} (Eq. 32)", run.events, dt)
    marks = ("bars on top: events" if len(run.events) > MAX_EVENT_LINES
             else "lines: event start/end")
    _plot_map(axes[2], fig, sim, sim.S, f"similarity S = |W'|·|W'| (Eq. 33); dotted: 6 Hz;"
              f" {marks}; hatched: cone of influence", run.events, dt)
    ax = axes[3]
    floor = max(float(sim.profile.max()) * 1e-8, 1e-300)
    ax.plot(sim.t, np.maximum(sim.profile, floor), color="k", lw=1.1,
            label="mean of S over 0–6 Hz")
    ax.plot(sim.t[sim.peaks], sim.profile[sim.peaks], "v", color="#ff7f0e", ms=9,
            label="detected peaks")
    ax.set_yscale("log")
    _shade_events(ax, run.events)
    fig.colorbar(axes[2].collections[0], ax=ax, pad=0.01).remove()
    _time_axes(ax, "S profile (–)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8, loc="best", ncol=2)
    fig.suptitle(f"Wavelet similarity: {first} vs {second}")
    return fig


@dataclass(frozen=True)
class FigureSpec:
    """One report figure: file name, caption and the function that draws it."""

    file: str
    caption: str
    draw: Callable[[Run, Scores], Figure | None]


FIGURES = (
    FigureSpec("bucket_force.png", "Force on the bucket tip; excavation (ground contact) and"
               " dumping periods shaded (paper Fig. 3).", figure_bucket_force),
    FigureSpec("torques.png", "Joint-1 torque tau1 and its external-force component tau_ex1"
               " (paper Fig. 4).", figure_torques),
    FigureSpec("torque_spectra.png", "Amplitude spectra of tau1 and tau_ex1, 0–10 Hz, linear"
               " and logarithmic (paper Fig. 5).", figure_torque_spectra),
    FigureSpec("seat_spectrum.png", "Seat pitch-acceleration spectrum (paper Fig. 7).",
               figure_seat_spectrum),
    FigureSpec("lumbar.png", "Lumbar-load proxy: L5/S1 compression in the remote cockpit and"
               " in the real machine, quasi-static and with the biodynamic trunk (paper Fig. 6,"
               " stand-in model).", figure_lumbar),
    FigureSpec("soil_feel.png", "The seat command next to the seat acceleration the soil"
               " caused (true_ddq1_soil), with its soil correlation, lag and gain.",
               figure_soil_feel),
)


def _study_rows(run: Run, scores: Scores) -> list[list[str]]:
    """The study's table (:data:`harness.report.study.STUDY`) for this run."""
    plant = plant_readings(run, scores.analysed)
    return [list(row) for row in study_rows(scores.table, plant)]


def _metric_rows(table: pd.DataFrame) -> list[list[str]]:
    return [
        [r.group, r.metric, r.signal, format_value(r.value), r.unit, r.description]
        for r in table.itertuples(index=False)
    ]


def report_title(run: Run) -> str:
    """``<scenario> with <design>`` (a log replay: the log's file name), else the folder."""
    meta = run.meta
    what = meta.get("scenario") or (Path(str(meta["log"])).name if meta.get("log") else None)
    if what is None:
        return run.directory.name if run.directory else "run"
    return f"{what} with {meta['design']}" if meta.get("design") else str(what)


def _why_different(meta: dict) -> str:
    """Why this run's numbers need not be the paper's: a simulated machine or a recorded log."""
    if meta.get("log"):
        return ("A recorded log's numbers differ from the paper's: the machine, its operator,"
                " the soil and the sensors are not the paper's test machine's, and R depends on"
                " how much of tau1 the bucket force carries in the work recorded. A log has no"
                " ground truth, so what needs the plant's truth or events is not computed.")
    return ("A simulated machine's numbers differ from the paper's: its soil model, operator"
            " timeline, base compliance and sensor noise are not the test machine's, and R"
            " depends on how much of tau1 the bucket force carries in this particular cycle.")


#: What a report folder holds (besides the mark of :func:`harness.publish.mark_folder`).
REPORT_ENTRIES = frozenset({"report.md", "report.html", "metrics.csv", "study.csv", "figures"})


#: How every report.md begins.
TITLE = "# salient-seat report: "


def _unmarked_report(folder: Path) -> bool:
    """True for a report folder written before report folders were marked."""
    try:
        with (folder / "report.md").open(encoding="utf-8") as text:
            return text.readline().startswith(TITLE) and (folder / "metrics.csv").is_file()
    except (OSError, UnicodeDecodeError):
        return False


def check_report_destination(out: str | Path, option: str = "--out") -> Path:
    """``out`` as a report folder: a new or empty folder or a report folder written earlier,
    never a folder of anything else (:func:`harness.publish.check_owned_folder`)."""
    return check_owned_folder(out, option, "report", REPORT_ENTRIES, _unmarked_report)


def build_report(run_dir: str | Path, out_dir: str | Path | None = None,
                 paper_sign: bool = False) -> Path:
    """Score a run directory and write the report into ``out_dir`` (default RUN_DIR/report).

    ``paper_sign`` draws the torques clockwise-positive, the paper's convention (labelled);
    the scores are sign-invariant. The report is written whole in a temporary folder beside
    ``out_dir`` and then takes its place, so an interruption leaves the earlier report or none.
    Returns the path of ``report.md``.
    """
    run = read_run(run_dir)
    out = check_report_destination(Path(out_dir) if out_dir is not None
                                   else run.directory / "report")
    scores = score_run(run)
    publish_folder(out, lambda folder: _write_report(folder, run, scores, paper_sign))
    return out / "report.md"


def _write_report(out: Path, run: Run, scores: Scores, paper_sign: bool) -> None:
    """Every file of the report of ``run`` into the folder ``out``, marked as a report."""
    mark_folder(out, "report")
    figures_dir = out / "figures"
    written: list[tuple[str, str]] = []
    notes = list(scores.notes)
    specs = [replace(spec, draw=lambda r, s: figure_torques(r, s, paper_sign))
             if spec.file == "torques.png" else spec for spec in FIGURES]
    for name in scores.analysed.similarities:
        specs.append(FigureSpec(
            f"similarity_{name.replace('~', '_vs_')}.png",
            f"Similarity maps of {name.replace('~', ' and ')}: normalised |W| of each, their"
            " product S with the events and the cone of influence, and S's 0–6 Hz profile with"
            " the detected peaks (paper Fig. 8).",
            lambda r, s, n=name: figure_similarity(r, s, n),
        ))
    for spec in specs:
        fig = spec.draw(run, scores)
        if fig is None:
            notes.append(f"figure {spec.file} skipped: the record lacks its signals")
            continue
        write_atomic(figures_dir / spec.file, png_bytes(fig))
        written.append((spec.file, spec.caption))
    csv = scores.table.to_csv(index=False)
    write_atomic(out / "metrics.csv", csv.encode("utf-8"))
    paper = _study_rows(run, scores)
    study = pd.DataFrame(paper, columns=list(STUDY_COLUMNS)).to_csv(index=False)
    write_atomic(out / "study.csv", study.encode("utf-8"))
    meta = run.meta
    info = [
        ["scenario", str(meta.get("scenario", "n/a"))],
        ["design", str(meta.get("design", "n/a"))],
        ["machine", run.machine.name],
        ["record", f"{run.t.size} samples, {run.t[-1] - run.t[0] + run.dt:.2f} s at"
                   f" {1 / run.dt:g} Hz"],
        ["events", ", ".join(f"{k} {a:g}–{b:g} s" for k, a, b in
                             run.events[["kind", "t_start", "t_end"]].itertuples(index=False))
         or "none"],
    ]
    if meta.get("plant_notes"):
        info.append(["plant", "; ".join(str(n) for n in meta["plant_notes"])])
    metrics = _metric_rows(scores.table)
    metric_header = ["group", "metric", "signal", "value", "unit", "description"]
    why = _why_different(meta)
    title = report_title(run)
    md = [f"{TITLE}{title}", "", markdown_table(["", ""], info), "",
          "## Against the study", "", markdown_table(list(STUDY_COLUMNS), paper), "",
          why, "", "## Metrics", "", markdown_table(metric_header, metrics), ""]
    if notes:
        md += ["## Not computed", ""] + [f"- {n}" for n in notes] + [""]
    md += ["## Figures", ""]
    for file, caption in written:
        md += [f"![{caption}](figures/{file})", "", f"*{caption}*", ""]
    write_atomic(out / "report.md", "\n".join(md).encode("utf-8"))
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
             "table{border-collapse:collapse;margin:1em 0;font-size:0.9em}"
             "td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}"
             "th{background:#f3f3f3}img{max-width:100%}figure{margin:2em 0}")
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>salient-seat report:"
             f" {html.escape(title)}</title><style>{style}</style></head><body>",
             f"<h1>salient-seat report: {html.escape(title)}</h1>",
             html_table(["", ""], info), "<h2>Against the study</h2>",
             html_table(list(STUDY_COLUMNS), paper), f"<p>{html.escape(why)}</p>",
             "<h2>Metrics</h2>", html_table(metric_header, metrics)]
    if notes:
        parts += ["<h2>Not computed</h2><ul>"] + [f"<li>{html.escape(n)}</li>" for n in notes]
        parts += ["</ul>"]
    parts += ["<h2>Figures</h2>"]
    for file, caption in written:
        parts += [f"<figure><img src='figures/{html.escape(file)}' alt='{html.escape(caption)}'>"
                  f"<figcaption>{html.escape(caption)}</figcaption></figure>"]
    parts += ["</body></html>"]
    write_atomic(out / "report.html", "\n".join(parts).encode("utf-8"))
