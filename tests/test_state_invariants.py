"""Every FMU state a loader accepts round-trips (issue 21).

The state loaders check every invariant their stepping relies on (native:
components/native/lti.c ``lti_load``, support.c ``clock_load``, the models'
``model_load``; Python: ``DelayedLTI.from_state``, ``SampleClock.from_state``
and the blocks'): a delayed switch lies in ``(time, time + delay]``, the
switch times never decrease, ``last_input`` is the last input change, a
sample index lies in ``0 .. 2**62 - 1`` (``0`` when ``sample_time = 0``), a
queue holds at most ``MAX_PENDING`` switches.

- Property (hypothesis, derandomised): a state of an FMU, corrupted in one or
  two items (native: any item's value from the edges of its type and the
  values of the other items, counts with their entries, items dropped or
  repeated, checksum repaired, tests/native_state.py; Python: any number of
  the JSON state), is either refused or, once set, saves the same bytes
  (native), steps, saves, loads into a second instance and steps there exactly
  as in the first.
- Known answers: a switch time outside ``(time, time + delay]`` and a clock
  index at the limit are refused with the item named, in the same words by the
  native and the Python FMUs; the index just below the limit loads, and a
  sample that would reach the limit is refused.

The Python slaves pass the FMU's time to the blocks' loaders
(components/runtime/slaves/saved_state.py), so they check the switch times
as native does; MpcPrefilter refuses ``past_moves`` whose free response could
overflow (a move of 1e308 is refused at load, not a step later).
"""

from __future__ import annotations

import json
import math

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2OK
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import native_state
from components.runtime.lti import DelayedLTI
from components.runtime.sampling import INDEX_LIMIT, SampleClock
from components.system import COMPONENTS
from fmi_fuzz import nodes
from fmi_helpers import status_of
from native_helpers import NATIVE

H = 0.37
#: model -> parameters of a state with queued switches and a running sample clock
PARAMETERS = {
    "GrindingCircuit": {"g11_delay": 1.3, "g22_delay": 0.8},
    "Idob": {"sample_time": 0.5, "delay": 2.0},
    "FuzzyPrefilter": {"sample_time": 0.5},
    "Excitation": {"n1_noise_std": 0.01},
    "MpcPrefilter": {},
}
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                    suppress_health_check=list(HealthCheck))
def _inputs(o, name, k):
    names = [v.name for v in COMPONENTS[name].inputs]
    return status_of(lambda: o.set(**{n: 0.1 * ((k * 7 + 3 * j) % 5 - 2)
                                       for j, n in enumerate(names)})) if names else fmi2OK


def _started(o, name, steps=12):
    """``o`` after ``steps`` steps of H with changing inputs; its time."""
    o.start(0.0, PARAMETERS[name])
    for k in range(steps):
        _inputs(o, name, k)
        o.fmu.doStep(k * H, H)
    return steps * H


def _serialized(o) -> bytes:
    handle = o.fmu.getFMUstate()
    data = bytes(o.fmu.serializeFMUstate(handle))
    o.fmu.freeFMUstate(handle)
    return data


def _load(o, data: bytes) -> bool:
    """True if ``o`` took the state ``data`` (deserialized and set)."""
    try:
        handle = o.fmu.deSerializeFMUstate(data)
    except FMICallException:
        return False
    status = status_of(o.fmu.setFMUstate, handle)
    o.fmu.freeFMUstate(handle)
    return status == fmi2OK


def _outputs(o):
    names = [p.variable.name for p in o.model_description.outputs]
    try:
        return tuple(o.get(*names))
    except Exception:   # noqa: BLE001 - refused (FMPy raises): the same in both twins
        return "refused"


def _march(o, name, t, steps=3):
    """(statuses, outputs) of ``steps`` steps from ``t``, and the time after them."""
    trace = []
    for k in range(steps):
        status = status_of(o.fmu.doStep, t, H)
        t = t + H if status == fmi2OK else t
        trace.append((_inputs(o, name, k), status, _outputs(o)))
    return trace, t


def _round_trips(a, b, name, data: bytes, t: float, native: bool) -> bool:
    """Refused (False), or (True): saves the same (native), steps, saves, loads in b, steps
    as in a."""
    if not _load(a, data):
        return False
    if native:
        assert _serialized(a) == data
    _, t = _march(a, name, t)
    again = _serialized(a)
    assert _load(b, again), b.texts()[-2:]
    assert _march(a, name, t) == _march(b, name, t)
    assert _serialized(a) == _serialized(b)
    return True


def _native_corruptions(data: bytes):
    _, entries = native_state.items(data)
    n = len(entries)
    item = st.integers(0, n - 1).flatmap(lambda k: st.sampled_from(
        native_state.candidates(entries, k)).map(lambda v: ["item", k, v]))
    counts = [k for k, (tag, v) in enumerate(entries) if tag == ord("I") and v <= 100]
    shape = st.one_of(st.tuples(st.sampled_from(["drop", "dup"]), st.integers(0, n - 1)),
                      st.tuples(st.just("count"), st.sampled_from(counts),
                                st.sampled_from([-1, 1, 2]))).map(list)
    return st.one_of(st.lists(item, min_size=1, max_size=2), shape.map(lambda c: [c]))


@pytest.mark.parametrize("name", NATIVE)
def test_every_accepted_native_state_round_trips(open_native, name):
    a, b, source = open_native(name, "a"), open_native(name, "b"), open_native(name, "s")
    t = _started(source, name)
    base = _serialized(source)
    accepted = []

    @SETTINGS
    @given(corruptions=_native_corruptions(base))
    def check(corruptions):
        data = base
        for corr in corruptions:
            try:
                data = native_state.mutate(data, corr)
            except (ValueError, IndexError):
                return
        _, entries = native_state.items(data)
        time = native_state.bits_real(entries[native_state.TIME_ITEM][1]) \
            if len(entries) > native_state.TIME_ITEM else t
        accepted.append(_round_trips(a, b, name, data, time, native=True))

    check()
    assert 5 <= sum(accepted) < len(accepted), (sum(accepted), len(accepted))


def _json_candidates(tree, old):
    others = sorted({v for _, v in nodes(tree) if type(v) in (int, float)} - {old})[:8]
    if type(old) is int:
        return [-1, 0, 1, old + 1, old - 1, 2**62 - 1, 2**62, *others]
    return [0.0, -0.0, -1.0, 1e308, old + 1.0, old - 1.0, old * 2.0 + 1.0,
            math.nextafter(old, math.inf), math.nextafter(old, -math.inf), *others,
            *(math.nextafter(float(o), math.inf) for o in others)]


def _set(tree, path, value):
    parent = tree
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = value
    return tree


@pytest.mark.parametrize("name", list(PARAMETERS))
def test_every_accepted_python_state_round_trips(open_fmu, name):
    a, b, source = open_fmu(name, "a"), open_fmu(name, "b"), open_fmu(name, "s")
    _started(source, name)
    base = json.loads(_serialized(source))
    numbers = [(list(p), v) for p, v in nodes(base) if type(v) in (int, float)]
    corruption = st.sampled_from(numbers).flatmap(lambda pv: st.sampled_from(
        _json_candidates(base, pv[1])).map(lambda new: (pv[0], new)))
    queued = [(p, v) for p, v in numbers if "pending" in p and p[-1] == 0]
    pending = queued[-1] if queued else None      # the last switch of the last queue
    accepted = []

    @SETTINGS
    @given(corruptions=st.lists(corruption, min_size=1, max_size=2))
    def check(corruptions):
        tree = json.loads(json.dumps(base))
        for path, value in corruptions:
            _set(tree, path, value)
        accepted.append(_round_trips(a, b, name, json.dumps(tree).encode(),
                                     float(tree["time"]), native=False))

    if pending:   # a switch queued past time + delay
        check = example(corruptions=[(pending[0], pending[1] + 100.0)])(check)
    moves = [p for p, _ in numbers if "past_moves" in p]
    if moves:     # a past move whose free response overflows
        check = example(corruptions=[(moves[0], 1e308)])(check)
    check()
    assert 5 <= sum(accepted) < len(accepted), (sum(accepted), len(accepted))


# -- known answers -----------------------------------------------------------------------
def _native_items(o):
    data = _serialized(o)
    return data, native_state.items(data)[1]


def _block_start(name):
    itf = COMPONENTS[name]
    return native_state.HEADER_ITEMS + len(itf.inputs) + len(itf.parameters) + 1  # has_block


def _refusal(o, data):
    assert not _load(o, data)
    return next(t for t in reversed(o.texts()) if "invalid FMU state" in t or
                "cannot deserialise" in t)


@pytest.mark.parametrize("where", ["past time + delay", "at time"])
def test_a_native_switch_outside_time_and_delay_is_refused(open_native, where):
    o = open_native("GrindingCircuit")
    _started(o, "GrindingCircuit")
    data, entries = _native_items(o)
    count = _block_start("GrindingCircuit") + 2 + 2     # g11: x[0], x[1], v, last_input
    assert entries[count][0] == ord("I") and entries[count][1] > 0    # switches are queued
    t = native_state.bits_real(entries[native_state.TIME_ITEM][1])
    bad = math.nextafter(t + 1.3, math.inf) if where == "past time + delay" else t
    text = _refusal(o, native_state.mutate(data, ["item", count + 1,
                                                 native_state.real_bits(bad)]))
    assert (f"state g11.pending[0][0] = {bad!r} is outside (time, time + delay] = "
            f"({t!r}, {t + 1.3!r}]") in text, text


def test_a_switch_outside_time_and_delay_is_refused_by_the_python_block():
    block = DelayedLTI([1.0], [1.0, 1.0], delay=2.0)
    state = {"x": [0.0], "v": 0.0, "last_input": 1.0, "pending": [[12.0, 1.0]]}
    block.from_state(dict(state), "g11", time=10.0)                 # 12 in (10, 12]
    for switch, time in ((12.5, 10.0), (10.0, 10.0)):
        with pytest.raises(ValueError, match=rf"state g11\.pending\[0\]\[0\] = {switch} is "
                                             rf"outside \(time, time \+ delay\] = "
                                             rf"\({time}, 12\.0\]"):
            block.from_state(dict(state, pending=[[switch, 1.0]]), "g11", time=time)
    with pytest.raises(ValueError, match=r"g11\.last_input = 2\.0 must be the last pending "
                                         r"switch's value 1\.0"):
        block.from_state(dict(state, last_input=2.0), "g11", time=10.0)
    with pytest.raises(ValueError, match=r"g11\.last_input = 2\.0 must be v = 0\.0"):
        block.from_state(dict(state, last_input=2.0, pending=[]), "g11", time=10.0)


def test_native_and_python_say_the_same_of_a_clock_at_the_limit(open_native, open_fmu):
    native, python = open_native("FuzzyPrefilter"), open_fmu("FuzzyPrefilter")
    texts = []
    for o, is_native in ((native, True), (python, False)):
        _started(o, "FuzzyPrefilter")
        data = _serialized(o)
        for index, refused in ((INDEX_LIMIT, True), (INDEX_LIMIT - 1, False)):
            if is_native:
                _, entries = native_state.items(data)
                changed = native_state.mutate(data, ["item", len(entries) - 1, index])
            else:
                tree = json.loads(data)
                tree["block"]["clock"]["next_index"] = index
                changed = json.dumps(tree).encode()
            assert _load(o, changed) is not refused
            if refused:
                text = _refusal(o, changed)
                texts.append(text[text.index("state fuzzy"):])
    assert texts[0] == texts[1] == ("state fuzzy.clock.next_index = 4611686018427387904 is "
                                    "outside [0, 4611686018427387903]")


def test_a_sample_that_would_reach_the_limit_is_refused():
    clock = SampleClock(1.0)
    clock.from_state({"next_index": INDEX_LIMIT - 1})
    with pytest.raises(ValueError, match=r"would take sample index 4611686018427387904, past "
                                         r"the clock's last index 4611686018427387903"):
        clock.index_after(0.0)
    with pytest.raises(ValueError, match=r"next_index = 1 is outside \[0, 0\]"):
        SampleClock(0.0).from_state({"next_index": 1})


@pytest.mark.parametrize("limits", [{}, {"u_min": -0.3, "u_max": 0.3}])
def test_the_native_mpc_takes_its_own_state_at_every_sample_and_replays_its_bits(open_native,
                                                                                 limits):
    """The native MpcPrefilter keeps its free response and updates it per move
    (components/native/mpc.c); its state holds the last N + Np moves and a load replays the
    updates. Saved at every sample of a loop that settles (T = H = 5 s, 260 samples: the
    127 + 60 kept moves wrap, the newest ones 1e-7 of those that left), every state loads
    into a second instance, which then steps to the same bits as the first."""
    a, b = open_native("MpcPrefilter", "a"), open_native("MpcPrefilter", "b")
    for o in (a, b):
        o.start(0.0, {"sample_time": 5.0, **limits})
    for k in range(260):
        y = (0.0, 0.0) if k < 3 else (1.0, -1.0)
        assert _load(b, _serialized(a)), (k, b.texts()[-2:])
        for o in (a, b):
            o.set(r1=1.0, r2=-1.0, y1=y[0], y2=y[1])
            assert status_of(o.fmu.doStep, k * 5.0, 5.0) == fmi2OK
        assert _outputs(a) == _outputs(b), k
    assert _outputs(a) != (0.0, 0.0)
