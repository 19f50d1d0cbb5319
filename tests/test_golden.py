"""Golden test: every claim verdict of the report, and the metrics behind them, pinned.

``tests/golden/report.json`` holds the verdict of every claim and the metrics
of every case of the four paper scenarios, from a full-length run of
``run_all`` on the Python FMUs (the report's). A change that flips a verdict
or moves a metric by more than 1e-9 (relative) fails here and shows up in
review. The test reruns it on the native set (the C blocks, with the Python
MpcPrefilter for the IDOB-MPC loop), three times faster: the native set
equals the Python set on every signal of every scenario's first 150 s
(``tests/test_native.py``), and reproduces the golden metrics of the
full-length runs to 5e-13. Regenerate on purpose with

    python tests/test_golden.py --write results

after ``python -m scenarios.run_all`` (the folder holds its results).
"""

from __future__ import annotations

import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

GOLDEN = Path(__file__).resolve().parent / "golden" / "report.json"
ROOT = Path(__file__).resolve().parents[1]


def snapshot(results: Path) -> dict:
    """Verdicts and case metrics of the results in ``results`` (paper scenarios, sweep)."""
    from scenarios.paper.claims import verdicts
    from scenarios.paper.report import load_all
    from scenarios.run_all import SCENARIOS
    loaded = load_all(results, list(SCENARIOS))
    out = {"verdicts": {f"{c.source} | {c.text}": holds for c, _, holds in verdicts(loaded)},
           "metrics": {}}
    for name in SCENARIOS:
        for key, record in loaded[name].cases.items():
            out["metrics"][f"{name}/{key}"] = None if record.metrics is None else {
                y: vars(m) for y, m in record.metrics.items()}
    return out


def _run_scenario(name: str, out: str, fmus: str) -> None:
    import importlib

    from scenarios.api import run_scenario
    scenario = importlib.import_module(f"scenarios.paper.{name}").build()
    scenario.plot = None          # the metrics are pinned, not the figures (tests/test_scenarios)
    run_scenario(scenario, Path(out), Path(fmus), verbose=False)


def _close(a, b) -> bool:
    if a is None or b is None:
        return a is b
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


@pytest.mark.slow
def test_claim_verdicts_and_metrics_are_the_golden_ones(native_dir, tmp_path):
    from scenarios.studies import alpha_sweep
    from scenarios.run_all import SCENARIOS
    golden = json.loads(GOLDEN.read_text())
    with ProcessPoolExecutor(max_workers=2) as pool:
        for job in [pool.submit(_run_scenario, n, str(tmp_path), str(native_dir))
                    for n in SCENARIOS]:
            job.result()
    # the bound claims need the boundaries (the MPC's for both step sizes): the grid
    # point below each prediction and the one above
    loops = ("fuzzy", "mpc")
    alpha_sweep.run_sweep(tmp_path, native_dir, progress=False, outers=loops,
                          windows={o: (1, 1) for o in loops})
    now = snapshot(tmp_path)
    assert now["verdicts"] == golden["verdicts"]
    assert set(now["metrics"]) == set(golden["metrics"])
    moved = []
    for case, outputs in golden["metrics"].items():
        for y, values in (outputs or {}).items():
            for metric, value in values.items():
                mine = now["metrics"][case][y][metric]
                if not _close(mine, value):
                    moved.append(f"{case} {y} {metric}: {mine} vs golden {value}")
    assert not moved, "\n".join(moved)


if __name__ == "__main__":
    if sys.argv[1:2] != ["--write"] or len(sys.argv) != 3:
        raise SystemExit("usage: python tests/test_golden.py --write <results folder>")
    sys.path.insert(0, str(ROOT))
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps(snapshot(Path(sys.argv[2])), indent=1, allow_nan=False) + "\n")
    print(f"wrote {GOLDEN}")
