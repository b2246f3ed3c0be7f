"""Where a report goes: it replaces only a report folder the tool wrote (never a folder of the
user's files), and it is written whole beside its destination and swapped in, so an
interruption leaves the earlier report or none, never part of one."""

from __future__ import annotations

from pathlib import Path

import pytest

import harness.report.run_report as run_report
from harness.cli import main
from harness.publish import MARKER
from tests.helpers.files import tree
from tests.helpers.synthetic_run import write_run


@pytest.fixture(scope="module")
def reported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A run and its report (``out``), written once; tests copy what they change."""
    run_dir = write_run(tmp_path_factory.mktemp("run") / "synthetic")
    out = run_dir.parent / "out"
    assert main(["report", str(run_dir), "--out", str(out)]) == 0
    return run_dir, out


def test_a_report_folder_is_marked_and_can_be_written_again(reported):
    run_dir, out = reported
    assert (out / MARKER).is_file() and (out / "report.md").is_file()
    (out / "report.md").write_text("stale")
    assert main(["report", str(run_dir), "--out", str(out)]) == 0
    assert (out / "report.md").read_text().startswith(run_report.TITLE)
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".out.")]


def test_a_folder_of_the_user_s_files_is_refused_and_left_alone(reported, tmp_path, capsys):
    run_dir, _ = reported
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.md").write_text("my own report")
    before = tree(tmp_path)
    assert main(["report", str(run_dir), "--out", str(mine)]) == 2
    err = capsys.readouterr().err
    assert f"--out {mine}: folder exists and is not a report folder" in err, err
    assert "refusing to replace it" in err and len(err.splitlines()) == 1
    assert tree(tmp_path) == before


def test_a_report_folder_holding_the_user_s_notes_is_refused(reported, tmp_path, capsys):
    run_dir, _ = reported
    assert main(["report", str(run_dir), "--out", str(tmp_path / "r")]) == 0
    (tmp_path / "r" / "notes.txt").write_text("mine")
    before = tree(tmp_path)
    assert main(["report", str(run_dir), "--out", str(tmp_path / "r")]) == 2
    assert "report folder also holds notes.txt" in capsys.readouterr().err
    assert tree(tmp_path) == before


def test_a_report_written_before_folders_were_marked_is_replaced(reported, tmp_path):
    run_dir, _ = reported
    out = tmp_path / "r"
    assert main(["report", str(run_dir), "--out", str(out)]) == 0
    (out / MARKER).unlink()
    assert main(["report", str(run_dir), "--out", str(out)]) == 0
    assert (out / MARKER).is_file()


def _interrupt_after(monkeypatch: pytest.MonkeyPatch, figures: int) -> None:
    """Make the report's figure writing raise KeyboardInterrupt after ``figures`` figures."""
    drawn = []
    real = run_report.png_bytes

    def png_bytes(fig):
        if len(drawn) == figures:
            raise KeyboardInterrupt
        drawn.append(fig)
        return real(fig)

    monkeypatch.setattr(run_report, "png_bytes", png_bytes)


def test_an_interrupted_report_leaves_the_earlier_one_intact(reported, tmp_path, monkeypatch,
                                                             capsys):
    run_dir, _ = reported
    out = tmp_path / "r"
    assert main(["report", str(run_dir), "--out", str(out)]) == 0
    before = tree(tmp_path)
    _interrupt_after(monkeypatch, 3)
    assert main(["report", str(run_dir), "--out", str(out), "--paper-sign"]) == 130
    assert "interrupted (nothing is left half-written)" in capsys.readouterr().err
    assert tree(tmp_path) == before


def test_an_interrupted_first_report_leaves_nothing(reported, tmp_path, monkeypatch):
    run_dir, _ = reported
    _interrupt_after(monkeypatch, 3)
    assert main(["report", str(run_dir), "--out", str(tmp_path / "r")]) == 130
    assert list(tmp_path.iterdir()) == []
