"""Every command checks its destinations before any work: a file where a folder is expected,
a folder where a file is, a path under a file, a folder nothing can be written in; each is one
line naming the option and the path, exit status 2, nothing run and nothing written."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import harness.simulation.runner as runner
import harness.studies.acceptance as acceptance
import harness.studies.bench as bench
import models.fmu.build as build
from harness.cli import main
from tests.helpers.files import assert_refused_in_one_line, tree
from tests.helpers.synthetic_run import write_run

#: The acceptance runs themselves, which ``place`` replaces by a failure.
RUN_ACCEPTANCE = acceptance.run_acceptance


def _never(*_args, **_kwargs):
    pytest.fail("the command started its work before refusing its destination")


@pytest.fixture
def place(tmp_path, monkeypatch):
    """The test's folder as the current one, with a file ``afile``, a folder ``adir``, a run
    ``run`` and a signal file ``sig.csv``; the commands' work replaced by a failure."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("mine")
    (tmp_path / "adir").mkdir()
    (tmp_path / "adir" / "SalientSeat.fmu").mkdir()  # a folder where an FMU would go
    write_run(tmp_path / "run")
    (tmp_path / "sig.csv").write_text("t,q1,q2,q3,q4\n0,0,0,0,0\n")
    for module, name in ((runner, "run_scenario"), (bench, "run_sweep"),
                         (acceptance, "run_acceptance"), (build, "ensure_fmu")):
        monkeypatch.setattr(module, name, _never)
    return tmp_path


CASES = [
    (["report", "run", "--out", "afile"], "--out afile: is a file"),
    (["report", "run", "--out", "afile/sub"], "--out afile/sub: "),
    (["bench", "bucket_impact", "--out", "afile"], "--out afile: is a file"),
    (["bench", "bucket_impact", "--out", "afile/sub"], "--out afile/sub: "),
    (["accept", "bucket_impact", "--junit", "afile/j.xml"], "--junit afile/j.xml: "),
    (["accept", "bucket_impact", "--junit", "adir"], "--junit adir: is a folder"),
    (["accept", "bucket_impact", "--out", "afile"], "--out afile: is a file"),
    (["build-fmu", "--out", "afile"], "--out afile: is a file"),
    (["build-fmu", "--out", "adir"], "--out adir/SalientSeat.fmu: is a folder"),
    (["build-ssp", "--out", "afile"], "--out afile: is a file"),
    (["build-ssp", "--out", "afile/sub"], "--out afile/sub: "),
    (["soak", "--hours", "0.01", "--json", "afile/x.json"], "--json afile/x.json: "),
    (["soak", "--hours", "0.01", "--json", "adir"], "--json adir: is a folder"),
    (["run", "bucket_impact", "--out", "/proc/xx"], "--out /proc/xx: cannot write in /proc"),
    (["main", "--out", "afile"], "--out afile: is a file"),
    (["main", "--out", "afile/sub"], "--out afile/sub: "),
    (["main", "--out", "/proc/xx"], "--out /proc/xx: cannot write in /proc"),
    (["decompose", "--input", "sig.csv", "--output", "adir"], "--output adir: is a folder"),
    (["decompose", "--input", "sig.csv", "--output", "afile/o.csv"], "--output afile/o.csv: "),
]


@pytest.mark.parametrize(("arguments", "expected"), CASES, ids=[" ".join(c[0]) for c in CASES])
def test_a_bad_destination_is_one_line_before_any_work(place, capsys, arguments, expected):
    assert_refused_in_one_line(place, capsys, arguments, expected)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes in read-only folders")
@pytest.mark.parametrize("arguments", [
    ["report", "run", "--out", "locked/report"],
    ["bench", "bucket_impact", "--out", "locked/bench"],
    ["accept", "bucket_impact", "--junit", "locked/j.xml"],
    ["build-ssp", "--out", "locked"],
    ["soak", "--hours", "0.01", "--json", "locked/x.json"],
    ["main", "--out", "locked/main"],
])
def test_a_read_only_destination_is_refused_before_any_work(place, capsys, arguments):
    locked = place / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        assert main(arguments) == 2
        assert "no permission to write there" in capsys.readouterr().err
    finally:
        locked.chmod(0o755)
    assert list(locked.iterdir()) == []


@pytest.mark.parametrize("link", ["same", "symlink", "hardlink"])
def test_decompose_refuses_to_write_over_its_input(place, capsys, link):
    output = {"same": Path("sig.csv"), "symlink": Path("adir/alias.csv"),
              "hardlink": Path("adir/hard.csv")}[link]
    if link == "symlink":
        output.symlink_to(place / "sig.csv")
    elif link == "hardlink":
        os.link("sig.csv", output)
    before = tree(place)
    assert main(["decompose", "--input", "sig.csv", "--output", str(output)]) == 2
    err = capsys.readouterr().err
    assert f"--output {output}: is the --input file sig.csv" in err, err
    assert tree(place) == before


def test_main_refuses_a_folder_of_the_user_s_files(place, capsys):
    mine = place / "mine"
    mine.mkdir()
    (mine / "decomposition.parquet").write_bytes(b"the user's own table")
    before = tree(place)
    assert main(["main", "--out", "mine"]) == 2
    err = capsys.readouterr().err
    assert "--out mine: folder exists and is not a main folder" in err, err
    assert "refusing to replace it" in err
    assert tree(place) == before


def test_bench_refuses_a_folder_of_the_user_s_files(place, capsys):
    """``bench --out`` writes summary.csv, bench.md … into its folder: one holding a user's
    own files (and no benchmark's cases) is refused before any case runs."""
    mine = place / "mine"
    mine.mkdir()
    (mine / "summary.csv").write_text("the user's own summary")
    (mine / "notes.txt").write_text("mine")
    before = tree(place)
    assert main(["bench", "bucket_impact", "--out", "mine"]) == 2
    err = capsys.readouterr().err
    assert "--out mine: holds notes.txt, which a benchmark's report does not write" in err, err
    assert tree(place) == before


def test_a_benchmark_s_report_elsewhere_has_its_case_figures(soil_benchmark, tmp_path, capsys):
    """``report BENCH --out NEW`` draws each case from the benchmark's own traces (it looked
    for them in NEW and drew none), the same figures as the benchmark's folder holds; into a
    folder of the user's files it writes nothing."""
    bench_dir, _, _ = soil_benchmark
    out = tmp_path / "elsewhere"
    assert main(["report", str(bench_dir), "--out", str(out)]) == 0
    drawn = sorted(p.name for p in (out / "figures").iterdir())
    assert drawn and drawn == sorted(p.name for p in (bench_dir / "figures").iterdir())
    assert (out / "bench.md").read_text() == (bench_dir / "bench.md").read_text()
    again = tmp_path / "again"
    again.mkdir()
    (again / "report.md").write_text("mine")
    assert main(["report", str(bench_dir), "--out", str(again)]) == 2
    assert "holds report.md, which a benchmark's report does not write" in capsys.readouterr().err
    assert [p.name for p in again.iterdir()] == ["report.md"]


@pytest.mark.parametrize("folder", ["run", "mine"])
def test_accept_refuses_a_run_directory_or_a_folder_of_the_user_s_files(place, capsys, folder):
    """``accept --out`` writes its cases into its folder: a run directory or a folder of the
    user's own files is refused by name before any case runs, and left as it was."""
    (place / "mine").mkdir()
    (place / "mine" / "notes.txt").write_text("mine")
    before = tree(place)
    assert main(["accept", "bucket_impact", "--out", folder]) == 2
    assert capsys.readouterr().err == (
        f"salient-seat accept: error: --out {folder}: folder exists and is not an accept folder"
        " (no .salient-seat written by salient-seat accept); refusing to replace it (nothing"
        " was changed; choose another --out)\n")
    assert tree(place) == before


@pytest.fixture
def cases_written(monkeypatch):
    """The acceptance cases replaced by one case record written into the folder (no case
    found for the limits: each fails, exit 1), so a test sees what accept does to its folder."""
    import pandas as pd

    def sweep(cases, out_dir, *_args, **_kwargs):
        (Path(out_dir) / "cases").mkdir(parents=True, exist_ok=True)
        (Path(out_dir) / "cases" / "case.json").write_text('{"status": "failed"}')
        return pd.DataFrame(columns=["scenario", "design", "status", "error"])

    monkeypatch.setattr(acceptance, "run_acceptance", RUN_ACCEPTANCE)
    monkeypatch.setattr(acceptance, "run_sweep", sweep)


def test_accept_writes_again_into_the_folder_it_wrote_and_nothing_else(place, capsys,
                                                                        cases_written):
    from harness.publish import marker_kind

    acc = place / "acc"
    assert main(["accept", "bucket_impact", "--out", "acc", "--junit", "acc/j.xml"]) == 1
    assert marker_kind(acc) == "accept"
    (acc / "bench.md").write_text("# the report salient-seat report wrote here")
    assert main(["accept", "bucket_impact", "--out", "acc", "--junit", "acc/j.xml"]) == 1
    capsys.readouterr()
    (acc / "notes.txt").write_text("mine")
    before = tree(place)
    assert main(["accept", "bucket_impact", "--out", "acc"]) == 2
    assert capsys.readouterr().err == (
        "salient-seat accept: error: --out acc: accept folder also holds j.xml, notes.txt,"
        " which salient-seat accept did not write; refusing to replace it (nothing was changed;"
        " choose another --out)\n")
    assert tree(place) == before


def test_accept_takes_a_folder_it_wrote_before_it_marked_its_folders(place, cases_written):
    """An unmarked folder holding only ``cases/`` is what accept wrote before; a benchmark's
    folder (its cases beside its report) is not accept's."""
    from harness.publish import marker_kind

    (place / "old" / "cases").mkdir(parents=True)
    (place / "old" / "cases" / "k.json").write_text('{"status": "ok"}')
    assert main(["accept", "bucket_impact", "--out", "old"]) == 1
    assert marker_kind(place / "old") == "accept"
    (place / "bench" / "cases").mkdir(parents=True)
    (place / "bench" / "cases" / "k.json").write_text('{"status": "ok"}')
    (place / "bench" / "bench.md").write_text("# a benchmark")
    before = tree(place)
    assert main(["accept", "bucket_impact", "--out", "bench"]) == 2
    assert tree(place) == before
