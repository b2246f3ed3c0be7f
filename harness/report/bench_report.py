"""The benchmark's outputs: tidy table, design summary, figures and a Markdown/HTML report.

Per conditioning (ranked separately): the ranking table and the Pareto figure of feel kept
against load removed, each design labelled with its soil lag. Per case (scenario × variation ×
conditioning, up to :data:`MAX_CASE_FIGURES`): the seat command of each design over the
machine's soil-caused seat acceleration ``true_ddq1_soil``, their amplitude spectra, and the
case's table. Every file is written atomically.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from harness.errors import DestinationError
from harness.publish import (
    check_folder_destination,
    format_value,
    html_table,
    markdown_table,
    png_bytes,
    write_atomic,
)
from harness.scores import spectra
from harness.scores.metrics import SOIL_TRUTH
from harness.signals import write_table
from harness.studies.bench import (
    COMMAND,
    FEEL_PAIR,
    LOAD_SCORES,
    NAIVE,
    SOIL_ANTIPHASE,
    SOIL_CORRELATION,
    SOIL_GAIN,
    SOIL_LAG,
    is_bench_directory,
    read_traces,
)
from harness.studies.ranking import (
    FEEL_FLOOR,
    SUMMARY_COLUMNS,
    design_summary,
    with_relative_load,
)

#: Case groups drawn at most (the rest are in the tables).
MAX_CASE_FIGURES = 12
FREQ_MAX_PLOT = 10.0
CASE_COLUMNS = ["design", "feel_kept", "load_removed", SOIL_CORRELATION, SOIL_LAG, SOIL_GAIN,
                SOIL_ANTIPHASE, f"similarity.f1.{FEEL_PAIR}", *[f"rel.{s}" for s in LOAD_SCORES]]
CASE_HEADER = ["design", "feel kept", "load removed", "soil corr.", "lag (s)", "gain",
               "anti-phase", "event F1", "4–5 Hz", "W_e r.m.s.", "VDV", "lumbar", "lumbar (bio)"]


def _cell(value: object) -> str:
    if value is None or (not isinstance(value, str) and pd.isna(value)):
        return "—"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | float | np.number):
        return format_value(float(value))
    return str(value)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.]+", "_", text).strip("_")


def _colours(designs: list[str]) -> dict[str, str]:
    return {d: f"C{i % 10}" for i, d in enumerate(designs)}


def figure_pareto(summary: pd.DataFrame, scored: pd.DataFrame, conditioning: str) -> Figure:
    """Feel kept against load removed at one conditioning: every case faint, each design's
    mean numbered by its rank (the legend gives its name and soil lag), the first front
    joined, designs that keep no feel crossed."""
    fig = Figure(figsize=(10.5, 5.8), layout="constrained")
    ax = fig.add_subplot()
    colours = _colours(list(summary["design"]))
    for design, group in scored.groupby("design"):
        ax.scatter(group["load_removed"], group["feel_kept"], s=12, alpha=0.25,
                   color=colours.get(design, "grey"))
    points = summary.dropna(subset=["feel_kept", "load_removed"])
    for row in points.itertuples():
        place = "–" if pd.isna(row.rank) else f"{row.rank}."
        lag = "lag n/a" if pd.isna(row.soil_lag) else f"lag {row.soil_lag:.2f} s"
        ax.scatter(row.load_removed, row.feel_kept, s=80, marker="o" if row.keeps_feel else "X",
                   color=colours[row.design], edgecolor="black", zorder=3,
                   label=f"{place} {row.design} ({lag})")
    ranked = points.dropna(subset=["rank"])
    spots = ranked.groupby([ranked["load_removed"].round(4), ranked["feel_kept"].round(4)])
    for (x, y), group in spots:  # designs at one point (equal at this conditioning) share it
        ax.annotate(",".join(str(r) for r in group["rank"]), (x, y), fontsize=8,
                    textcoords="offset points", xytext=(6, 4))
    front = summary[summary["pareto_front"] == 1].sort_values("load_removed")
    ax.plot(front["load_removed"], front["feel_kept"], "k--", lw=1, label="Pareto front")
    ax.axhline(FEEL_FLOOR, color="0.5", ls=":", lw=1, label=f"feel floor {FEEL_FLOOR:g}")
    ax.set_xlabel("load removed  (1 − mean load score relative to naive)")
    ax.set_ylabel("feel kept  (soil correlation × timeliness × size)")
    ax.set_title(f"Seat-filter designs at conditioning {conditioning}")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0)
    return fig


def figure_case_commands(rows: pd.DataFrame, traces: dict[str, pd.DataFrame],
                         title: str) -> Figure | None:
    """Each design's seat command over the soil-caused seat acceleration, one axis each."""
    designs = [d for d in rows["design"] if d in traces]
    if not designs:
        return None
    fig = Figure(figsize=(10, 1.7 * len(designs) + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(designs), 1, sharex=True, sharey=True))
    colours = _colours(list(rows["design"]))
    for ax, design in zip(axes, designs, strict=True):
        frame = traces[design]
        row = rows[rows["design"] == design].iloc[0]
        if SOIL_TRUTH in frame:
            ax.plot(frame["t"], frame[SOIL_TRUTH], color="k", lw=0.9,
                    label="machine: soil-caused (true_ddq1_soil)")
        ax.plot(frame["t"], frame[COMMAND], color=colours[design], lw=0.9,
                label=f"{design}: seat command")
        corr, lag, gain = (row.get(c, np.nan) for c in (SOIL_CORRELATION, SOIL_LAG, SOIL_GAIN))
        ax.set_title(f"{design}: soil correlation {_cell(corr)}, lag {_cell(lag)} s,"
                     f" gain {_cell(gain)}", fontsize=9)
        ax.set_ylabel("rad/s²")
        ax.grid(alpha=0.3)
        ax.margins(x=0)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    return fig


def figure_case_spectra(rows: pd.DataFrame, traces: dict[str, pd.DataFrame],
                        title: str) -> Figure | None:
    """Amplitude spectra (0–10 Hz) of each design's seat command and of the soil-caused
    seat acceleration."""
    designs = [d for d in rows["design"] if d in traces]
    if not designs:
        return None
    fig = Figure(figsize=(10, 4.8), layout="constrained")
    ax = fig.subplots()
    colours = _colours(list(rows["design"]))
    first = traces[designs[0]]
    dt = float(first["t"].iloc[1] - first["t"].iloc[0])
    curves = [(design, traces[design][COMMAND], colours[design], 1.0) for design in designs]
    if SOIL_TRUTH in first:
        curves.insert(0, ("soil-caused (true_ddq1_soil)", first[SOIL_TRUTH], "k", 1.6))
    for label, x, colour, width in curves:
        values = x.to_numpy(dtype=float)
        if not np.any(values):
            continue
        sp = spectra.amplitude_spectrum(values, dt, remove_mean=True)
        keep = (sp.f > 0) & (sp.f <= FREQ_MAX_PLOT)
        ax.plot(sp.f[keep], sp.A[keep], color=colour, lw=width, label=label)
    ax.axvspan(*spectra.RESONANCE_BAND, color="#9467bd", alpha=0.12, lw=0,
               label="4–5 Hz (human resonance)")
    ax.set_yscale("log")
    ax.set_xlim(0, FREQ_MAX_PLOT)
    ax.grid(True, alpha=0.3, which="both")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("amplitude (rad/s², log)")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    return fig


def _case_groups(scored: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    columns = ["conditioning", "scenario", "backend",
               *sorted(c for c in scored.columns if c.startswith("var."))]
    groups = []
    for keys, rows in scored.groupby(columns, sort=True, dropna=False):
        keys = keys if isinstance(keys, tuple) else (keys,)
        named = dict(zip(columns, keys, strict=True))
        varied = ", ".join(f"{c[4:]}={_cell(v)}" for c, v in named.items()
                           if c.startswith("var.") and not pd.isna(v))
        label = (f"{named['scenario']}{f' [{varied}]' if varied else ''},"
                 f" {named['backend']}, conditioning {named['conditioning']}")
        order = [NAIVE, *sorted(d for d in rows["design"] if d != NAIVE)]
        rows = rows.set_index("design").loc[[d for d in order if d in set(rows["design"])]]
        groups.append((label, rows.reset_index()))
    return groups


def _summary_rows(summary: pd.DataFrame) -> list[list[str]]:
    rows = []
    for r in summary.itertuples(index=False):
        values = [getattr(r, c) for c in SUMMARY_COLUMNS]
        front = SUMMARY_COLUMNS.index("pareto_front")
        if not r.keeps_feel:
            values[front] = r.standing
        rows.append([_cell(v) for v in values])
    return rows


#: What :func:`write_bench_outputs` writes into its folder (besides ``cases/``, the sweep's).
BENCH_REPORT_FILES = ("bench.csv", "bench.parquet", "summary.csv", "bench.md", "bench.html")


def is_bench_report_entry(path: Path) -> bool:
    """True for a file or folder :func:`write_bench_outputs` writes (or a sweep's ``cases/``)."""
    if path.name in ("cases", "figures"):
        return path.is_dir() and not path.is_symlink()
    return path.is_file() and (path.name in BENCH_REPORT_FILES
                               or (path.name.startswith("pareto_") and path.suffix == ".png"))


def check_bench_report_destination(out_dir: str | Path, option: str = "--out") -> Path:
    """``out_dir`` as the folder a benchmark's report is written into: new, a benchmark's
    folder (where only the report's own files are replaced), or one holding only what a
    benchmark's report writes, so a user's own files are never replaced; otherwise a
    :class:`~harness.errors.DestinationError` naming what is there."""
    out_dir = check_folder_destination(out_dir, option)
    if out_dir.is_dir() and not is_bench_directory(out_dir):
        foreign = sorted(p.name for p in out_dir.iterdir() if not is_bench_report_entry(p))
        if foreign:
            raise DestinationError(
                f"{option} {out_dir}: holds {', '.join(foreign[:3])}"
                f"{' …' if len(foreign) > 3 else ''}, which a benchmark's report does not"
                " write; refusing to write into it (give a new folder, or the benchmark's)")
    return out_dir


def write_bench_outputs(table: pd.DataFrame, out_dir: str | Path,
                        cases_dir: str | Path | None = None) -> pd.DataFrame:
    """Write ``bench.csv``/``bench.parquet``, ``summary.csv``, the figures, ``bench.md`` and
    ``bench.html`` into ``out_dir``, the case figures from the traces in ``cases_dir`` (the
    benchmark's folder; default ``out_dir``); return the summary."""
    out_dir = Path(out_dir)
    cases_dir = out_dir if cases_dir is None else Path(cases_dir)
    write_table(table, out_dir / "bench.csv")
    write_table(table, out_dir / "bench.parquet")
    ok = table[table["status"] == "ok"]
    failed = table[table["status"] != "ok"]
    summary = design_summary(table) if not ok.empty else pd.DataFrame(columns=SUMMARY_COLUMNS)
    write_table(summary, out_dir / "summary.csv")
    scored = with_relative_load(table) if not ok.empty else ok
    Table = tuple[list[str], list[list[str]]]
    sections: list[tuple[str, Table, list[tuple[str, str]]]] = []
    for conditioning, rows in summary.groupby("conditioning", sort=True):
        figures = []
        name = f"pareto_{_slug(conditioning)}.png"
        mine = scored[scored["conditioning"] == conditioning]
        write_atomic(out_dir / name, png_bytes(figure_pareto(rows, mine, conditioning)))
        figures.append((name, f"Feel kept against load removed at {conditioning}; each"
                        " design's mean labelled with its rank and its lag behind the"
                        " soil-caused seat motion (crossed: keeps no feel)."))
        sections.append((f"Ranking at conditioning {conditioning}",
                         (SUMMARY_COLUMNS, _summary_rows(rows)), figures))
    groups = _case_groups(scored) if not scored.empty else []
    notes = []
    if not scored.empty and scored["feel_kept"].isna().all():
        notes.append("Feel not scored: the runs have no true_ddq1_soil (a plant without the"
                     " counterfactual twin, or recorded logs); load is still relative to naive.")
    if len(groups) > MAX_CASE_FIGURES:
        notes.append(f"Figures for the first {MAX_CASE_FIGURES} of {len(groups)} cases; every"
                     " case is in the tables and in bench.csv.")
    for index, (label, rows) in enumerate(groups):
        figures = []
        if index < MAX_CASE_FIGURES:
            traces = {r.design: t for r in rows.itertuples()
                      if (t := read_traces(cases_dir, r.key)) is not None}
            stem = f"case_{index + 1:02d}_{_slug(label)}"[:80]
            for suffix, draw, caption in (
                ("commands", figure_case_commands,
                 "Each design's seat command over the machine's soil-caused seat"
                 " acceleration."),
                ("spectra", figure_case_spectra,
                 "Amplitude spectra of each design's seat command and of the soil-caused"
                 " seat acceleration."),
            ):
                fig = draw(rows, traces, label)
                if fig is not None:
                    name = f"{stem}_{suffix}.png"
                    write_atomic(out_dir / "figures" / name, png_bytes(fig))
                    figures.append((f"figures/{name}", caption))
        cells = [[_cell(r.get(c, np.nan)) for c in CASE_COLUMNS] for _, r in rows.iterrows()]
        sections.append((f"Case: {label}", (CASE_HEADER, cells), figures))
    fail_rows = [[r.scenario, r.design, r.conditioning, r.status, r.error]
                 for r in failed.itertuples()]
    intro = (
        f"{len(table)} cases: {len(ok)} ok, {len(failed)} failed or crashed; scenarios:"
        f" {', '.join(sorted(table['scenario'].unique()))}. Every design runs at the"
        " benchmark's online conditioning (its own cond_pass_hz/cond_stop_hz replaced), naive"
        " at the same conditioning is the load reference."
    )
    legend = (
        "Feel kept = max(r − r⁻, 0) × (1 − lag/0.5 s) × min(gain, 1/gain) of the seat command"
        " against the plant's soil-caused seat acceleration (true_ddq1_soil), r its soil"
        " correlation and r⁻ its strongest anti-correlation at shorter lags; load removed ="
        " 1 − mean of 4–5 Hz content, W_e r.m.s. and VDV, quasi-static and biodynamic"
        " lumbar-proxy fluctuation, each relative to naive on the same case. Ranked per"
        f" conditioning by Pareto front, then by the sum; a design with feel kept below"
        f" {FEEL_FLOOR:g} keeps no feel and is not ranked. Case tables show loads relative"
        " to naive."
    )
    md = ["# salient-seat design benchmark", "", intro, "", legend, ""]
    md += [f"*{n}*\n" for n in notes]
    page = ["<!doctype html><meta charset='utf-8'><title>salient-seat benchmark</title>",
            "<style>body{font-family:sans-serif;max-width:70em;margin:2em auto}"
            "table{border-collapse:collapse}td,th{padding:2px 8px;border-bottom:1px solid #ddd}"
            "img{max-width:100%}</style>",
            "<h1>salient-seat design benchmark</h1>", f"<p>{html.escape(intro)}</p>",
            f"<p>{html.escape(legend)}</p>"]
    page += [f"<p><em>{html.escape(n)}</em></p>" for n in notes]
    for title, (header, cells), figures in sections:
        md += [f"## {title}", "", markdown_table(header, cells), ""]
        page += [f"<h2>{html.escape(title)}</h2>", html_table(header, cells)]
        for file, caption in figures:
            md += [f"![{caption}]({file})", "", f"*{caption}*", ""]
            page.append(f"<figure><img src='{html.escape(file)}' alt='{html.escape(caption)}'>"
                        f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    if fail_rows:
        header = ["scenario", "design", "conditioning", "status", "error"]
        md += ["## Failed cases", "", markdown_table(header, fail_rows), ""]
        page += ["<h2>Failed cases</h2>", html_table(header, fail_rows)]
    write_atomic(out_dir / "bench.md", "\n".join(md).encode())
    write_atomic(out_dir / "bench.html", "\n".join(page).encode())
    return summary
