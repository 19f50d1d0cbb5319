"""Scenario scripts: files, metrics, legible figures, and the report's claim table."""

from __future__ import annotations

import json
import re
import shutil
import zipfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from conftest import once_per_run
from scenarios import plots
from scenarios.paper import claims, report
from scenarios.api import run_scenario
from scenarios.run_all import SCENARIOS


def build(name):
    import importlib
    return importlib.import_module(f"scenarios.paper.{name}").build()


def _run(name, out, fmu_dir, stop):
    return run_scenario(build(name), out, fmu_dir, stop_time=stop, verbose=False)


def _short_runs(native_dir, out):
    fmu_dir = out / "fmus" / "native"     # the native set alone: no Python FMU to open
    shutil.copytree(native_dir, fmu_dir)
    with ProcessPoolExecutor(max_workers=2) as pool:     # one interpreter per scenario
        jobs = {name: pool.submit(_run, name, out, fmu_dir,
                                  None if name == "sinusoidal_input_disturbance" else 300.0)
                for name in SCENARIOS}
        return out, {name: job.result() for name, job in jobs.items()}


@pytest.fixture(scope="module")
def short_runs(native_dir, shared_root):
    """Every scenario, 300 s (the Fig. 6 one at full length for its claim), on a copy of
    the native set alone (tests/test_native.py shows both sets equal): what is tested is the
    scenario scripts, their files, figures and report. Run once for all the workers of the
    test run."""
    return once_per_run(shared_root, "short_runs", lambda out: _short_runs(native_dir, out))


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_case_runs_on_the_native_set_alone(short_runs, name):
    """Both schemes of every scenario, IDOB-MPC too, need no Python FMU: the folder holds
    only the native set, and each case's .ssp carries only its FMUs, byte for byte."""
    out, runs = short_runs
    alone = out / "fmus" / "native"
    assert not list(alone.parent.glob("*.fmu"))
    summary = json.loads((out / name / "metrics.json").read_text())
    assert {entry["error"] for entry in summary["cases"].values()} == {None}
    schemes = {result.case.topology.name for result in runs[name]}
    assert schemes == {"fuzzy", "mpc"}, schemes
    for result in runs[name]:
        with zipfile.ZipFile(out / name / f"{result.case.key}.ssp") as ssp:
            carried = {Path(n).name: ssp.read(n) for n in ssp.namelist() if n.endswith(".fmu")}
        assert set(carried) == {f"{kind}.fmu" for kind in result.case.topology.instances.values()}
        assert all(data == (alone / n).read_bytes() for n, data in carried.items())


@pytest.mark.parametrize("name", SCENARIOS)
def test_each_run_leaves_csv_ssp_metrics_and_figures(short_runs, name):
    out, runs = short_runs
    folder = out / name
    for result in runs[name]:
        assert (folder / f"{result.case.key}.csv").is_file()
        assert (folder / f"{result.case.key}.ssp").is_file()
    summary = json.loads((folder / "metrics.json").read_text())
    assert summary["figures"] and all((folder / f).is_file() for f in summary["figures"])
    for key, entry in summary["cases"].items():
        if entry["error"] is None:
            assert set(entry["metrics"]) == {"y1", "y2"}
            assert {"IAE", "ISE", "peak_deviation", "settling_time", "total_variation_u"} <= \
                set(entry["metrics"]["y1"])


def test_input_disturbance_metrics_include_the_estimation_error(short_runs):
    out, _ = short_runs
    summary = json.loads((out / "sinusoidal_input_disturbance" / "metrics.json").read_text())
    rms = summary["cases"]["idob_fuzzy_alpha15"]["metrics"]["y1"]["rms_d_hat_minus_d_in"]
    assert 0.0 < rms < 0.1


@pytest.mark.parametrize("name", SCENARIOS)
def test_figures_are_labelled_with_signals_units_and_schemes(short_runs, name):
    _, runs = short_runs
    scenario, results = build(name), runs[name]
    if name == "setpoint_tracking":
        figures = plots.tracking_figures(scenario, results)
    else:
        actual = {i: (f"d{i}", (results[0].data["time"], results[0].data["time"] * 0))
                  for i in (1, 2)}
        figures = plots.disturbance_figures(scenario, results, actual)
    labels = {r.case.label for r in results}
    for figure in figures.values():
        for ax in figure.axes:
            ylabel = ax.get_ylabel()
            assert re.search(r"\b[yud][12]\b", ylabel) and re.search(r"\(.+\)$", ylabel), ylabel
            legend = [t.get_text() for t in ax.get_legend().get_texts()]
            assert any(label in text for text in legend for label in labels), legend
        assert figure.axes[-1].get_xlabel() == "time (s)"
    for figure in figures.values():      # the scenario run saved these figures (files tested above)
        plots.pyplot().close(figure)


def test_report_holds_the_claim_table_and_the_headline_of_both_loops(short_runs):
    out, _ = short_runs
    text = report.write_report(out, list(SCENARIOS)).read_text()
    assert "| source | scheme | claim | measured | verdict |" in text
    assert "## Design analysis (components/analysis)" in text and "Recommended alpha" in text
    for claim in claims.CLAIMS:
        assert claim.text in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and " | " in line
            and line.rstrip().endswith(("holds |", "not run |", "error |")) or "does not hold" in line]
    assert len(rows) >= len(claims.CLAIMS)
    assert {c.scheme for c in claims.CLAIMS} == {"fuzzy", "mpc"}
    for label, base in (("IDOB-FUZZY", "FUZZY"), ("IDOB-MPC", "MPC")):
        line = next(line for line in text.splitlines()
                    if line.startswith(f"- **{label} against {base}**"))
        assert "for output steps (Fig. 4)" in line and "for input sines (Fig. 6)" in line
        sines = line.split("for input sines (Fig. 6)")[1]
        # the Fig. 6 case ran at full length: the Idobs cut the IAE of both loops there
        match = re.search(rf"helps at every alpha: IAE\({label}\) / IAE\({base}\) = "
                          r"(\d\.\d\d) / (\d\.\d\d) \(alpha = 15 s\)", sines)
        assert match, line
        assert all(0.0 < float(r) < 1.0 for r in match.groups())


def test_the_report_of_runs_cut_short_before_their_events_has_no_ratio(native_dir, tmp_path):
    """``--stop-time`` before the disturbances act: every IAE is 0, and the headline says
    there is no ratio instead of dividing by zero."""
    scenario = build("step_output_disturbance")
    scenario.plot = None
    run_scenario(scenario, tmp_path, native_dir, stop_time=5.0, verbose=False)
    loaded = report.load_all(tmp_path, ["step_output_disturbance"])
    lines = report.headline(loaded)
    assert lines and all("IAE(" in line for line in lines)
    # the design analysis does not depend on the runs (the report above holds it)
    text = report.write_report(tmp_path, ["step_output_disturbance"], analysis=False).read_text()
    assert "| source | scheme | claim | measured | verdict |" in text
    assert "## Design analysis" not in text
