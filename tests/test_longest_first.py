"""The start order of the tests (tests/longest_first.py): the longest at both workers' heads."""

from types import SimpleNamespace

from longest_first import LONGEST, longest_first


def _items(ids):
    return [SimpleNamespace(nodeid=i) for i in ids]


def test_the_longest_tests_head_both_halves_and_nothing_is_lost():
    fuzz = "tests/test_fuzz.py::test_random_call_sequences"
    ids = [f"tests/test_a.py::test_{k}" for k in range(20)] + [
        f"{fuzz}[MpcPrefilter]", f"{fuzz}[GrindingCircuit]", f"{fuzz}[Idob]",
        "tests/test_scenarios.py::test_x[1]", "tests/test_scenarios.py::test_y"]
    ordered = longest_first(_items(ids))
    assert sorted(i.nodeid for i in ordered) == sorted(ids)
    half = len(ids) // 2                        # what worksteal gives the first worker
    first, second = [i.nodeid for i in ordered[:half]], [i.nodeid for i in ordered[half:]]
    assert LONGEST["tests/test_scenarios.py::"] > LONGEST[f"{fuzz}[MpcPrefilter]"]
    assert first[:2] == ["tests/test_scenarios.py::test_x[1]", "tests/test_scenarios.py::test_y"]
    assert second[0] == f"{fuzz}[MpcPrefilter]"              # the next longest, other half
    assert all(not n.startswith("tests/test_a.py") for n in first[:2] + second[:1])
    others = [n.nodeid for n in ordered if n.nodeid.startswith("tests/test_a")]
    assert others == [n for n in ids if n.startswith("tests/test_a")]   # in their order


def test_a_collection_without_long_tests_keeps_its_order():
    ids = [f"tests/test_b.py::test_{k}" for k in range(7)]
    assert [i.nodeid for i in longest_first(_items(ids))] == ids
