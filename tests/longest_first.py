"""The order the tests start in: the longest first, on both pytest-xdist workers.

pytest-xdist's ``worksteal`` (pyproject's addopts) hands the first worker the first
half of the collection and the second worker the rest, then lets an idle worker take
the tail of the other's queue. A long test left at the end of a queue runs alone while
the other worker idles. So the tests measured longest (``pytest --durations``, seconds
on the 2-core machine, below) go to the heads of the two halves, assigned longest first
to the half with less of them (LPT), and everything else follows in collection order.
Only the order changes; no test depends on it, and a test missing from the table is
just not moved. Standard library only.
"""

from __future__ import annotations

#: node id prefix -> seconds measured; every test a prefix matches stays together (a
#: prefix without ``[`` takes every parameter, a module's prefix every test that shares
#: its fixtures)
LONGEST = {
    # the slow suite (-m slow)
    "tests/test_fuzz.py::test_random_call_sequences[MpcPrefilter]": 26,
    "tests/test_golden.py::test_claim_verdicts_and_metrics_are_the_golden_ones": 15,
    "tests/test_sanitizers.py::test_fuzzer_on_the_sanitized_fmus_with_leak_checks[MpcPrefilter]": 15,
    "tests/test_fmi3_hosts.py::test_windows_binaries_under_wine_equal_the_linux_ones": 15,
    "tests/test_native_platforms.py::test_win64_binary_under_wine_equals_linux": 14,
    "tests/test_fuzz.py::test_random_call_sequences[GrindingCircuit]": 12,
    "tests/test_sanitizers.py::test_fuzzer_on_the_sanitized_fmus_with_leak_checks[GrindingCircuit]": 10,
    "tests/test_fuzz.py::test_random_call_sequences[Idob]": 9,
    "tests/test_sanitizers.py::test_fuzzer_on_the_sanitized_fmus_with_leak_checks[Excitation]": 8,
    "tests/test_monte_carlo.py::test_two_workers_give_the_per_sample_results_of_one": 8,
    "tests/test_benchmark.py::test_benchmark_smoke_writes_every_ratio": 8,
    "tests/test_fuzz.py::test_random_call_sequences[Excitation]": 8,
    "tests/test_sanitizers.py::test_fuzzer_on_the_sanitized_fmus_with_leak_checks[Idob]": 7,
    "tests/test_tune_gains.py::test_full_length_objective_at_the_span2_gains": 7,
    "tests/test_native.py::test_every_scenario_on_the_native_set_equals_the_python_set": 21,
    "tests/test_analysis.py::test_predicted_bound_agrees_with_the_co_simulation_sweep": 11,
    "tests/test_sanitizers.py::test_fuzzer_on_the_sanitized_fmus_with_leak_checks[FuzzyPrefilter]": 6,
    "tests/test_fuzz.py::test_random_call_sequences[FuzzyPrefilter]": 6,
    "tests/test_fmi3_hosts.py::test_random_call_sequences_on_the_fmi3_state_machine": 20,
    "tests/test_fault_injection.py::test_sigkill_at_random_moments": 5,
    # the quick suite
    "tests/test_scenarios.py::": 45,    # the whole module: its runs are one shared fixture
    "tests/test_native_hosts.py::test_random_call_sequences_on_the_native_fmus": 17,
    "tests/test_tune_gains.py::test_objective_is_finite_and_lower_at_the_span2_gains": 8,
    "tests/test_master.py::test_gauss_seidel_equals_the_reference_on_fig6": 6,
    "tests/test_native_mpc.py::test_the_qp_solver_equals_daqp_on_1000_seeded_problems": 5,
    "tests/test_foreign_loop.py::test_a_scenario_around_the_plant_fmu": 5,
    "tests/test_analysis.py::test_siso_bound_is_stable_in_simulation_of_the_single_loop": 6,
}


def longest_first(items: list) -> list:
    """``items`` (pytest's collection) reordered as the module docstring says."""
    groups: dict[str, list] = {}
    rest = []
    for item in items:
        key = next((k for k in LONGEST if item.nodeid.startswith(k)), None)
        if key is None:
            rest.append(item)
        else:
            groups.setdefault(key, []).append(item)
    halves: tuple[list, list] = ([], [])
    load = [0.0, 0.0]
    for key in sorted(groups, key=LONGEST.get, reverse=True):
        side = 0 if load[0] <= load[1] else 1
        halves[side].extend(groups[key])
        load[side] += LONGEST[key]
    room = len(items) // 2 - len(halves[0])       # worksteal's first half: len // 2 items
    if room < 0 or room > len(rest):
        return items
    return halves[0] + rest[:room] + halves[1] + rest[room:]
