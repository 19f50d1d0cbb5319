"""The one runner and results that can be trusted (issue: one runner, one FMU session).

Known answers: the same case through the scenario, alpha-sweep and Monte
Carlo paths gives byte-identical CSVs; every failure trigger found by the
fault-injection review is recorded against its case (or refused by name)
while the other cases still run.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from components.cosim.ssp import LIBCOSIM_SERIAL
from components.cosim.ssp import Experiment as SspExperiment
from components.cosim.ssp_read import read_ssp
from components.results import read_csv, write_csv
from components.system import loop_parameters
from scenarios.paper import report
from scenarios.studies import alpha_sweep, monte_carlo
from scenarios.api import Scenario, run_scenario
from scenarios.parallel import run_case_task
from scenarios.records import RunRecord
from scenarios.runner import Case, Experiment, classify_stability, run_case


def _scenario(name, cases, stop=30.0, plot=None, **setup):
    return Scenario(name, f"test scenario {name}", cases, Experiment(stop, **setup), plot=plot)


def test_one_case_through_the_three_paths_gives_identical_csvs(fmu_dir, tmp_path):
    case = alpha_sweep.case(15.0, 0.1)
    experiment = alpha_sweep.experiment(60.0)
    scenario = Scenario("one", "one case", [case], experiment)
    run_scenario(scenario, tmp_path / "scenario", fmu_dir, verbose=False)
    sweep = tmp_path / "sweep"
    run_case_task({"case": case, "experiment": experiment, "folder": str(sweep),
                   "fmus": str(fmu_dir)})
    # the Monte Carlo path: its own case builder, given this plant, scheme and excitation
    mc = tmp_path / "mc"
    mc_case = monte_carlo.case(0, {}, "idob_fuzzy")
    mc_case = Case(case.key, case.label, {**mc_case.parameters, **case.parameters})
    run_case_task({"case": mc_case, "experiment": experiment, "folder": str(mc),
                   "fmus": str(fmu_dir)})
    texts = [(p / f"{case.key}.csv").read_bytes() for p in
             (tmp_path / "scenario" / "one", sweep, mc)]
    assert texts[0] == texts[1] == texts[2]
    assert len(read_csv(sweep / f"{case.key}.csv")) == 601
    # the kept archive: libcosim steps its instances in the calling thread
    _, kept = read_ssp(tmp_path / "scenario" / "one" / f"{case.key}.ssp", tmp_path / "kept")
    assert kept == SspExperiment(0.0, 60.0, 0.1, LIBCOSIM_SERIAL)


def test_a_parameter_typo_is_recorded_and_the_other_cases_run(fmu_dir, tmp_path):
    typo = loop_parameters()
    typo["idob1"]["alhpa"] = 12.0
    cases = [Case("typo", "typo", typo), Case("fine", "fine", loop_parameters())]
    run_scenario(_scenario("typo", cases), tmp_path, fmu_dir, verbose=False)
    summary = json.loads((tmp_path / "typo" / "metrics.json").read_text())
    assert "idob1 has no parameter 'alhpa'" in summary["cases"]["typo"]["error"]
    assert summary["cases"]["fine"]["error"] is None
    assert len(read_csv(tmp_path / "typo" / "typo.csv")) == 0        # zero rows, readable
    assert len(read_csv(tmp_path / "typo" / "fine.csv")) == 301


def test_every_case_failing_still_writes_metrics_and_records_the_plot_error(fmu_dir, tmp_path):
    from scenarios.paper import sinusoidal_input_disturbance as fig6
    bad = loop_parameters(alpha=(-1.0, -1.0))
    cases = [Case("a", "a", bad), Case("b", "b", bad)]
    results = run_scenario(_scenario("failing", cases, plot=fig6.plot), tmp_path, fmu_dir,
                           verbose=False)
    assert all(r.error and "alpha must be > 0" in r.error for r in results)
    summary = json.loads((tmp_path / "failing" / "metrics.json").read_text())
    assert set(summary["cases"]) == {"a", "b"}
    assert all(not c["stable"] and c["stability"].startswith("failed") for c in
               summary["cases"].values())
    assert summary["errors"]["figures"].startswith("StopIteration")


@pytest.mark.parametrize("rows_written", [301, 7])
def test_an_interrupt_after_a_csv_is_written_still_lists_that_case(fmu_dir, tmp_path,
                                                                   monkeypatch, rows_written):
    """Every CSV of an interrupted run has its record: here the interrupt comes
    after the second case wrote its (whole or partial) CSV, before run_case returned."""
    import scenarios.api as api
    real_run_case = api.run_case

    def interrupted_second(case, experiment, folder, fmus):
        if case.key == "first":
            return real_run_case(case, experiment, folder, fmus)
        record, data = real_run_case(case, experiment, folder, fmus)
        write_csv(Path(folder) / f"{case.key}.csv", data[:rows_written])
        raise KeyboardInterrupt("signal 2")

    monkeypatch.setattr(api, "run_case", interrupted_second)
    cases = [Case(k, k, loop_parameters()) for k in ("first", "second", "third")]
    with pytest.raises(KeyboardInterrupt):
        run_scenario(_scenario("cut", cases), tmp_path, fmu_dir, verbose=False)
    summary = json.loads((tmp_path / "cut" / "metrics.json").read_text())
    assert summary["interrupted"] == "signal 2"
    assert set(summary["cases"]) == {p.stem for p in (tmp_path / "cut").glob("*.csv")} \
        == {"first", "second"}
    second = summary["cases"]["second"]
    assert second["rows"] == rows_written and second["error"] == "interrupted: signal 2"
    assert not second["stable"] and second["metrics"] is None
    assert summary["cases"]["first"]["error"] is None


@pytest.mark.parametrize("replaced", [False, True])
def test_an_interrupt_while_plotting_still_publishes_every_case(fmu_dir, tmp_path, replaced):
    """Ctrl-C after the last case, during the figures: the cases are kept, marked interrupted.
    Also when a clean-up error replaced the interrupt (it is never a figure error)."""
    def interrupted_plot(scenario, results, folder):
        try:
            raise KeyboardInterrupt("signal 2")
        except KeyboardInterrupt:
            if replaced:
                raise ValueError("Can't close the ZIP file")
            raise

    cases = [Case(k, k, loop_parameters()) for k in ("first", "second")]
    with pytest.raises(KeyboardInterrupt):
        run_scenario(_scenario("late", cases, plot=interrupted_plot), tmp_path, fmu_dir,
                     verbose=False)
    summary = json.loads((tmp_path / "late" / "metrics.json").read_text())
    assert summary["interrupted"] == "signal 2" and "figures" not in summary
    assert summary["errors"] == {}                 # never recorded as a figure error
    assert set(summary["cases"]) == {"first", "second"}
    assert all(len(read_csv(tmp_path / "late" / f"{k}.csv")) == 301 for k in summary["cases"])


def _raised(outer, cause=None, context=None):
    error = outer
    error.__cause__, error.__context__ = cause, context
    return error


@pytest.mark.parametrize("error, found", [
    (ValueError("plain"), False),
    (_raised(ValueError("zip"), context=KeyboardInterrupt("signal 2")), True),
    (_raised(RuntimeError("master"), cause=_raised(ValueError("zip"),
                                                   context=KeyboardInterrupt("signal 2"))), True),
    (_raised(RuntimeError("master"), cause=ValueError("no interrupt")), False),
])
def test_interrupt_behind_follows_causes_and_contexts(error, found):
    from components.runtime.errors import interrupt_behind
    behind = interrupt_behind(error)
    assert (behind is not None) == found and (not found or str(behind) == "signal 2")


def test_an_error_that_replaced_an_interrupt_stops_the_run(fmu_dir, tmp_path, monkeypatch):
    """e.g. zipfile's ValueError when Ctrl-C came while the case's .ssp was written."""
    import scenarios.runner as runner

    def replaced(case, experiment, fmus, folder, *options):
        try:
            raise KeyboardInterrupt("signal 2")
        except KeyboardInterrupt:
            raise ValueError("Can't close the ZIP file while there is an open writing handle")

    monkeypatch.setattr(runner, "_simulate", replaced)
    case = Case("cut", "cut", loop_parameters())
    with pytest.raises(KeyboardInterrupt, match="signal 2"):
        run_case(case, Experiment(30.0), tmp_path, fmu_dir)
    assert len(read_csv(tmp_path / "cut.csv")) == 0


def test_a_short_stop_time_is_recorded_not_fatal(fmu_dir, tmp_path):
    from scenarios.paper import sinusoidal_input_disturbance as fig6
    scenario = fig6.build()
    scenario.cases = [c for c in scenario.cases if c.key == "fuzzy"]
    run_scenario(scenario, tmp_path, fmu_dir, stop_time=300.0, verbose=False)
    summary = json.loads((tmp_path / scenario.name / "metrics.json").read_text())
    assert summary["cases"]["fuzzy"]["error"] is None
    assert "at least 16 samples" in summary["errors"]["scenario_metrics"]
    assert summary["figures"]


def test_an_infinite_metric_is_stored_as_null_with_its_reason(tmp_path):
    record = RunRecord("k", "k", True, None, False, "diverged", None, 3)
    from scenarios.records import finite_or_none
    assert finite_or_none(math.inf, "y1.IAE", record.null_reasons) is None
    assert record.null_reasons == {"y1.IAE": "not finite (inf)"}
    text = json.dumps(record.to_json(), allow_nan=False)
    assert RunRecord.from_json(json.loads(text)) == record


def test_a_diverging_run_is_unstable_by_the_one_rule(fmu_dir, tmp_path):
    experiment = Experiment(200.0, events={1: 50.0, 2: 50.0})
    case = alpha_sweep.case(1.25 ** 3, 0.1)          # far below the stability bound
    record, data = run_case(case, experiment, tmp_path, fmu_dir)
    assert not record.stable and record.stability.startswith(("diverged", "not settled"))
    assert classify_stability(data, experiment, "boom") == (False, "failed: boom")


def _rows(t, r, y):
    data = np.zeros(len(t), dtype=[(n, float) for n in ("time", "excitation.r1", "excitation.r2",
                                                         "plant.y1", "plant.y2")])
    data["time"], data["excitation.r1"], data["excitation.r2"] = t, r, r
    data["plant.y1"] = data["plant.y2"] = y
    return data


@pytest.mark.parametrize("response, verdict", [
    (lambda t: 0.1 * (1 - np.exp(-t / 20)), (True, "stable")),          # settles at the set point
    (lambda t: 0.1 * (1 - np.exp(-t / 20)) + 0.02 * np.sin(0.2 * t),   # keeps oscillating
     (False, "not settled: y1 is still outside the 5 % band at the end")),
])
def test_a_set_point_step_is_judged_on_its_error_not_on_y(response, verdict):
    t = np.arange(0.0, 1000.0, 0.1)
    data = _rows(t, np.full_like(t, 0.1), response(t))
    assert classify_stability(data, Experiment(1000.0, events={1: 0.0, 2: 0.0})) == verdict


@pytest.mark.parametrize("text, message", [
    ("time,a\n0,1\n0,2,3\n", "line 3: 3 fields, the header has 2"),
    ("time,a\n0,x\n", "line 2: not a number"),
    ("time,time\n", "line 1: empty or repeated column names"),
    ("", "no header line"),
])
def test_read_csv_refuses_a_malformed_file_naming_the_line(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_csv(path)


def test_read_csv_reads_a_zero_row_file(tmp_path):
    empty = np.zeros(0, dtype=[("time", float), ("plant.y1", float)])
    back = read_csv(write_csv(tmp_path / "empty.csv", empty))
    assert back.dtype.names == ("time", "plant.y1") and len(back) == 0


def test_the_report_names_a_file_it_cannot_read(tmp_path):
    folder = tmp_path / "step_output_disturbance"
    folder.mkdir()
    (folder / "metrics.json").write_text('{"scenario": "step_output_dist')
    with pytest.raises(ValueError, match="cannot read .*step_output_disturbance/metrics.json"):
        report.write_report(tmp_path, ["step_output_disturbance"])


def test_a_claim_whose_case_is_missing_is_an_error_naming_it(native_dir, tmp_path):
    from scenarios.paper import claims, step_output_disturbance
    scenario = step_output_disturbance.build()
    scenario.cases = [c for c in scenario.cases if c.key != "idob_fuzzy_alpha40"]
    scenario.plot = None          # the claims are read from the metrics, not the figures
    run_scenario(scenario, tmp_path, native_dir, stop_time=120.0, verbose=False)
    results = report.load_all(tmp_path, ["step_output_disturbance"])
    by_text = {c.text: (m, h) for c, m, h in claims.verdicts(results)}
    measured, holds = by_text["a smaller alpha speeds up rejection but gives a larger, "
                              "jittery response"]
    assert holds is False and "has no case 'idob_fuzzy_alpha40'" in measured
    measured, holds = by_text["the fluctuation frequencies are almost the same under both "
                              "schemes"]
    assert holds is None and measured.startswith("not run")
