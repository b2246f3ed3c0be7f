"""The command line: ``--help`` loads nothing heavy, input errors are one line with status 2, a
programming error shows its traceback, and library code never imports the command line."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from harness import cli
from models.errors import UserError

ROOT = Path(__file__).resolve().parents[2]
#: Modules that cost most of a second to import; only the commands that use them may.
HEAVY = ("casadi", "pandas", "matplotlib", "fmpy", "scipy", "pyarrow", "pywt")
COMMANDS = [name.rsplit(".", 1)[1].replace("_", "-") for name in cli.COMMANDS]


def imported_modules(*arguments: str) -> set[str]:
    """Top-level modules ``python -X importtime -m harness.cli ARGUMENTS`` imports."""
    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "harness.cli", *arguments],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "usage: salient-seat" in done.stdout
    names = set()
    for line in done.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            names.add(line.rsplit("|", 1)[1].strip().split(".")[0])
    return names


@pytest.mark.parametrize("arguments", [["--help"]] + [[name, "--help"] for name in COMMANDS])
def test_help_imports_no_heavy_module(arguments):
    names = imported_modules(*arguments)
    assert "harness" in names  # the importtime listing is really there
    assert not names & set(HEAVY), sorted(names & set(HEAVY))


def test_every_command_has_a_help():
    assert COMMANDS == ["main", "decompose", "run", "bench", "accept", "report", "build-fmu",
                        "build-ssp", "soak"]


def test_a_programming_error_shows_its_traceback(monkeypatch):
    import harness.commands.report as report

    def broken(_args):
        return {}["missing"]

    monkeypatch.setattr(report, "run", broken)
    with pytest.raises(KeyError, match="missing"):
        cli.main(["report", "somewhere"])


def test_an_input_error_is_one_line_with_status_2(tmp_path, capsys):
    assert cli.main(["report", str(tmp_path / "absent")]) == 2
    err = capsys.readouterr().err
    assert err == f"salient-seat report: error: {tmp_path / 'absent'}: not a run directory\n"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
    return out


def test_library_code_never_imports_the_command_line():
    library = [p for folder in ("harness", "models") for p in (ROOT / folder).rglob("*.py")
               if "commands" not in p.parts and p.name != "cli.py"]
    assert len(library) > 40
    for path in library:
        bad = {m for m in _imports(path) if m == "harness.cli" or m.startswith("harness.comm")}
        assert not bad, f"{path.relative_to(ROOT)} imports {bad}"


def test_the_command_line_catches_only_user_errors():
    handlers = [node for node in ast.walk(ast.parse((ROOT / "harness" / "cli.py").read_text()))
                if isinstance(node, ast.ExceptHandler)]
    assert sorted(ast.unparse(h.type) for h in handlers) == ["KeyboardInterrupt", "UserError"]


@pytest.mark.parametrize("arguments", [
    ["bench", "bucket_impact", "--workers", "-1"],
    ["bench", "bucket_impact", "--workers", "0"],
    ["bench", "bucket_impact", "--sample", "-1", "--range", "seed=1:5"],
    ["accept", "paper_cycle", "--workers", "-2"],
    ["accept", "paper_cycle", "--workers", "two"],
    ["soak", "--every", "0"],
    ["soak", "--chunk", "1.5"],
])
def test_counts_must_be_positive_integers(tmp_path, capsys, arguments):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as info:
        cli.main([*arguments, *(["--out", str(out)] if arguments[0] != "soak" else [])])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    option, value = arguments[-2:] if "--range" not in arguments else arguments[2:4]
    assert err == (f"salient-seat {arguments[0]}: error: argument {option}: expected a"
                   f" positive integer, got '{value}'"), err
    assert not out.exists()


@pytest.mark.parametrize("under", ["", "sub"])
def test_a_build_cache_that_is_a_file_is_one_line_before_any_work(tmp_path, monkeypatch,
                                                                  capsys, under):
    """``$SALIENT_SEAT_CACHE`` naming a file (or a place under one): refused by the command
    line before any command runs, so no benchmark case fails of it one by one."""
    import harness.studies.bench as bench
    from models.native import cache_dir

    (tmp_path / "afile").write_text("mine")
    setting = tmp_path / "afile" / under if under else tmp_path / "afile"
    monkeypatch.setenv("SALIENT_SEAT_CACHE", str(setting))
    monkeypatch.setattr(bench, "run_sweep", lambda *a, **k: pytest.fail("a case ran"))
    expected = (f"SALIENT_SEAT_CACHE={setting}: {tmp_path / 'afile'} is a file; expected a"
                " folder (an existing one or a new name) for the build cache")
    with pytest.raises(UserError) as info:
        cache_dir()
    assert str(info.value) == expected
    out = tmp_path / "bench"
    assert cli.main(["bench", "bucket_impact", "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"salient-seat bench: error: {expected}\n"
    assert not out.exists() and (tmp_path / "afile").read_text() == "mine"
