"""Gauss-Seidel schedule and algebraic-loop detection (DESIGN section 8)."""

import pytest

from components.schedule import AlgebraicLoopError, gauss_seidel_schedule
from components.system import COMPONENTS, CONNECTIONS, INSTANCES


def loop_schedule():
    itf = {n: COMPONENTS[t] for n, t in INSTANCES.items()}
    return gauss_seidel_schedule(
        list(INSTANCES),
        {n: {p.name: p.depends_on for p in i.outputs} for n, i in itf.items()},
        {n: i.input_names for n, i in itf.items()}, CONNECTIONS)


def test_every_input_is_set_from_an_output_already_read():
    known, order = set(), []
    for action in loop_schedule():
        order.append((action.kind, action.instance))
        if action.kind == "get":
            known.update(f"{action.instance}.{v}" for v in action.variables)
        else:
            assert set(action.sources) <= known, action
    assert order == [("get", "excitation"), ("set", "plant"), ("get", "plant"),
                     ("set", "fuzzy1"), ("get", "fuzzy1"), ("set", "fuzzy2"), ("get", "fuzzy2"),
                     ("set", "idob1"), ("get", "idob1"), ("set", "idob2"), ("get", "idob2"),
                     ("set", "plant")]
    plant_sets = [a.variables for a in loop_schedule() if a.kind == "set"
                  and a.instance == "plant"]
    assert plant_sets == [("d_out1", "d_out2", "n1", "n2"), ("u1", "u2", "d_in1", "d_in2")]


def test_all_sixteen_connections_are_scheduled():
    sets = [(src, f"{a.instance}.{v}") for a in loop_schedule() if a.kind == "set"
            for src, v in zip(a.sources, a.variables)]
    assert sorted(sets) == sorted(CONNECTIONS)


def test_algebraic_loop_is_named():
    outputs = {"a": {"y": ("u",)}, "b": {"y": ("u",)}, "c": {"y": ()}}
    inputs = {"a": ("u",), "b": ("u",), "c": ()}
    with pytest.raises(AlgebraicLoopError) as info:
        gauss_seidel_schedule(["a", "b", "c"], outputs, inputs,
                              [("a.y", "b.u"), ("b.y", "a.u")])
    assert info.value.loop == ["a.u", "a.y", "b.u", "b.y", "a.u"]
    assert "a.u -> a.y -> b.u -> b.y -> a.u" in str(info.value)


def test_feedthrough_free_cycle_is_not_a_loop():
    outputs = {"a": {"y": ()}, "b": {"y": ("u",)}}
    inputs = {"a": ("u",), "b": ("u",)}
    actions = gauss_seidel_schedule(["a", "b"], outputs, inputs, [("a.y", "b.u"), ("b.y", "a.u")])
    assert [(x.kind, x.instance) for x in actions] == [("get", "a"), ("set", "b"), ("get", "b"),
                                                         ("set", "a")]


@pytest.mark.parametrize("connections, message", [
    ([("a.nope", "b.u")], "unknown source variable a.nope"),
    ([("a.y", "b.v")], "unknown target variable b.v"),
    ([("a.y", "b.u"), ("c.y", "b.u")], "fed by both"),
])
def test_bad_connections(connections, message):
    outputs = {"a": {"y": ()}, "b": {"y": ("u",)}, "c": {"y": ()}}
    inputs = {"a": (), "b": ("u",), "c": ()}
    with pytest.raises(ValueError, match=message):
        gauss_seidel_schedule(["a", "b", "c"], outputs, inputs, connections)
