"""Monte Carlo on Dask: the same per-sample results for any number of workers; failures kept."""

from __future__ import annotations

import pytest

import json
import logging
from pathlib import Path


from scenarios.studies import monte_carlo

ROOT = Path(__file__).resolve().parents[1]


def test_plant_draws_are_seeded_per_sample():
    a = monte_carlo.draw_plant(1, 5, 0.1)
    assert a == monte_carlo.draw_plant(1, 5, 0.1)
    assert a != monte_carlo.draw_plant(1, 6, 0.1)
    for name, p in a.items():
        nominal = monte_carlo.NOMINAL[name]
        for field in monte_carlo.FIELDS:
            base = getattr(nominal, field)
            if base:
                assert 0.9 <= getattr(p, field) / base <= 1.1


@pytest.mark.slow
def test_two_workers_give_the_per_sample_results_of_one_and_failures_are_kept(native_dir,
                                                                            tmp_path):
    """All four schemes on the native set: the workers, the reuse and the failure record.

    The two-worker runs share one cluster (the command line's ``--scheduler``), the
    one-worker run starts its own (``--workers 1``): each worker process costs about
    1.5 s of CPU to start. The runs are 100 s long: no property depends on the length.
    """
    from dask.distributed import LocalCluster
    runs = {}

    def study(workers: int, *where: str) -> dict:
        out = tmp_path / f"w{workers}"
        monte_carlo.main(["--samples", "8", *where, "--stop-time", "100",
                          "--invalid-sample", "3", "--out", str(out), "--fmus", str(native_dir)])
        runs[workers] = json.loads((out / "monte_carlo" / "samples.json").read_text())
        assert (out / "monte_carlo" / "monte_carlo_iae.png").is_file()
        assert (out / "monte_carlo" / "samples.csv").is_file()
        return json.loads((out / "monte_carlo" / "metrics.json").read_text())

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.getLogger("distributed").getEffectiveLevel()) as cluster:
        study(2, "--scheduler", cluster.scheduler_address)
        # each worker extracting the FMUs for every run, and keeping every trace
        monte_carlo.run_monte_carlo(8, out=tmp_path / "fresh", fmus=native_dir,
                                    scheduler=cluster.scheduler_address, stop=100.0,
                                    invalid_samples=(3,), progress=False, traces=True,
                                    reuse=False)
    summary = study(1, "--workers", "1")
    assert runs[2] == runs[1]
    fresh = tmp_path / "fresh" / "monte_carlo"
    assert json.loads((fresh / "samples.json").read_text()) == runs[1]
    assert len(list((fresh / "runs").glob("*.csv"))) == 32 == len(list((fresh / "runs").glob("*.ssp")))
    assert not (tmp_path / "w2" / "monte_carlo" / "runs").exists()    # no traces by default
    failed = [s for s in runs[2] if s["error"]]
    assert [s["index"] for s in failed] == [3]
    assert "alpha must be > 0" in failed[0]["error"]
    finished = [s for s in runs[2] if not s["error"]]
    assert len(finished) == 7 and all(s[scheme]["IAE_y1"] > 0 for s in finished
                                      for scheme in monte_carlo.SCHEMES)
    assert all(summary[scheme]["samples"] == 8 and summary[scheme]["completed"] == 7
               for scheme in monte_carlo.SCHEMES)
    assert summary["schemes"] == list(monte_carlo.SCHEMES)
    assert summary["failed_samples"] == {"3": failed[0]["error"]}


def test_docs_say_how_to_use_an_existing_dask_cluster():
    """docs/studies.md (linked from the README) shows how to run on a running scheduler."""
    page = (ROOT / "docs" / "studies.md").read_text()
    assert "--scheduler tcp://" in page and "dask scheduler" in page.lower()
    assert "docs/studies.md" in (ROOT / "README.md").read_text()


@pytest.mark.parametrize("scheme, topology, idob, alpha", [
    ("idob_fuzzy", "fuzzy", True, 20.0), ("fuzzy", "fuzzy", False, 20.0),
    ("idob_mpc", "mpc", True, 23.0), ("mpc", "mpc", False, 23.0),
])
def test_each_scheme_runs_its_loop_on_the_drawn_plant(scheme, topology, idob, alpha):
    plant = monte_carlo.draw_plant(1, 0, 0.1)
    case = monte_carlo.case(0, plant, scheme)
    assert case.topology.name == topology and case.idob is idob
    assert case.parameters["idob1"]["enabled"] is idob and case.parameters["idob2"]["alpha"] == alpha
    assert case.parameters["plant"]["g21_K"] == plant["g21"].K
    assert ("mpc" in case.parameters) is (topology == "mpc")


def test_an_unknown_scheme_is_refused_before_anything_runs(tmp_path):
    with pytest.raises(ValueError, match=r"unknown Monte Carlo schemes \['pid'\]"):
        monte_carlo.run_monte_carlo(2, out=tmp_path, schemes=("pid",))
