"""``idobfuzzy``: one command with a subcommand per job, one-line errors, progress, clean output."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from scenarios.cli import COMMANDS, SCENARIO_NAMES, main

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args, cwd=ROOT, timeout=300):
    """``idobfuzzy ARGS`` in a fresh interpreter, output captured (not a terminal)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    return subprocess.run([sys.executable, "-m", "scenarios.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_help_lists_every_subcommand(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for name in ("build", "run", "scenario", "design", "sweep", "montecarlo", "report",
                 "cross-check", "bench"):
        assert f"\n  {name} " in text, name
    assert set(COMMANDS) >= {"build", "run", "scenario", "design", "sweep", "montecarlo",
                             "report", "cross-check", "bench"}


@pytest.mark.parametrize("name", [n for n in COMMANDS if n != "scenario"] + ["scenario"])
def test_each_subcommand_has_help_with_an_example(name, capsys):
    args = [name, SCENARIO_NAMES[0], "--help"] if name == "scenario" else [name, "--help"]
    with pytest.raises(SystemExit) as stop:
        main(args)
    assert stop.value.code == 0
    text = capsys.readouterr().out
    assert f"usage: idobfuzzy {name}" in text and "\nexample:\n  idobfuzzy " in text
    assert "-v, --verbose" in text


@pytest.mark.parametrize("args, says", [
    (["run", "--fast"], "idobfuzzy run: unrecognized arguments: --fast (see idobfuzzy run --help)"),
    (["sweep", "--outer", "pid"], "idobfuzzy sweep: argument --outer: invalid choice: 'pid'"),
    (["launch"], "idobfuzzy: unknown command 'launch'"),
    (["scenario", "fig9"], "idobfuzzy scenario: unknown scenario 'fig9'"),
    (["montecarlo", "--samples", "2", "--fmus", "/nonexistent/fmus"],
     "no FMUs in /nonexistent/fmus (GrindingCircuit.fmu"),
])
def test_a_wrong_option_or_folder_is_one_line_that_says_what_to_do(args, says):
    result = _cli(*args)
    assert result.returncode in (1, 2)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0] and "Traceback" not in result.stderr, \
        result.stderr
    if "--fmus" in args:
        assert "idobfuzzy build --dest /nonexistent/fmus" in lines[0]


def test_montecarlo_shows_a_line_per_run_and_no_library_warning(native_dir, tmp_path):
    result = _cli("montecarlo", "--samples", "4", "--fmus", str(native_dir), "--stop-time",
                  "100", "--scheme", "idob_fuzzy", "fuzzy", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    output = result.stdout + result.stderr
    progress = [line for line in result.stderr.splitlines() if line.startswith("[")]
    assert [line.split("]")[0] for line in progress] == [f"[{k}/8" for k in range(1, 9)]
    assert all(" done (" in line and " elapsed" in line for line in progress)
    assert "about" in progress[0] and "left" in progress[0]
    assert "WARNING" not in output and "Warning" not in output, output
    assert "monte carlo: 8 of 8 runs in " in result.stderr
    assert "idobfuzzy montecarlo: done in " in result.stderr.splitlines()[-1]
    assert "idob_fuzzy: 4/4 stable; median IAE " in result.stdout
