"""The loop FMUs (issue 12 deliverable 4, issue 18 item 5, issue 19): a closed loop as one FMU.

``IdobFuzzyLoop.fmu`` and ``IdobMpcLoop.fmu`` compile the blocks of a topology into one
binary, stepped by ``components/native/loop.c`` in the master's Gauss-Seidel order
(:mod:`components.loops`). So on the Fig. 6 case each one equals the master's
"gauss-seidel" mode on the same native FMUs (and is not its "jacobi" mode), for the
loop's step and for any other: its flags say it takes any step, and it does.
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.loops import LOOPS, loop_interface
from components.system import FIG6_EXCITATION
from fmi_helpers import Opened

TOLERANCE = 1e-9
STOP, H = 300.0, 0.1
#: loop -> its outputs' same-instant dependencies on its inputs
DEPENDENCIES = {
    "IdobFuzzyLoop": {"y1": ["d_out1"], "y2": ["d_out2"],        # the fuzzy PI feeds e through
                      **{f"{o}{i}": [f"d_out{i}", f"r{i}"] for o in ("u", "d_hat") for i in (1, 2)}},
    "IdobMpcLoop": {"y1": ["d_out1"], "y2": ["d_out2"],
                    **{o: ["d_out1", "d_out2", "r1", "r2"]
                       for o in ("u1", "u2", "d_hat1", "d_hat2")}},
}
#: loop -> (its blocks, in the plan's order)
BLOCKS = {"IdobFuzzyLoop": 6, "IdobMpcLoop": 5}


@pytest.fixture(scope="module", params=sorted(LOOPS))
def loop(request, native_dir, tmp_path_factory):
    """(name, FMU path, extracted directory) of each loop FMU."""
    from fmpy import extract
    path = native_dir / f"{request.param}.fmu"
    return request.param, path, extract(str(path), str(tmp_path_factory.mktemp(request.param)))


def _fig6_signals(names, stop, step):
    t = np.arange(round(stop / step) + 1) * step
    signals = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in names])
    signals["time"] = t
    signals["d_in1"] = signals["d_in2"] = 0.1 * np.sin(0.01 * t)
    return signals


def _master(native_dir, name, stop, step, mode="gauss-seidel"):
    spec = LOOPS[name]
    parameters = {k: dict(v) for k, v in spec.values.items()}
    parameters["excitation"].update(FIG6_EXCITATION)
    return simulate(loop_system(native_dir, parameters, spec.topology), step, stop, mode=mode,
                    record=list(spec.outputs.values()))


def test_valid_self_contained_and_its_table(loop):
    name, path, _ = loop
    spec = LOOPS[name]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert not md.coSimulation.needsExecutionTool
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    by = {c: [v.name for v in md.modelVariables if v.causality == c]
          for c in ("input", "output", "parameter")}
    assert by["input"] == ["r1", "r2", "d_in1", "d_in2", "d_out1", "d_out2"]
    assert by["output"] == ["y1", "y2", "u1", "u2", "d_hat1", "d_hat2"]
    assert by["parameter"] == [p.name for p in loop_interface(spec).parameters]
    assert {"alpha1", "alpha2", "n1_noise_std", "nominal_g22_delay"} <= set(by["parameter"])
    assert all(v.start is not None for v in md.modelVariables if v.causality == "parameter")
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps == DEPENDENCIES[name]
    assert len(spec.topology.instances) == BLOCKS[name]
    with zipfile.ZipFile(path) as zf:
        members = set(zf.namelist())
    for binary in (f"linux64/{name}.so", f"win64/{name}.dll", f"darwin64/{name}.dylib"):
        assert f"binaries/{binary}" in members
    assert {"sources/loop.c", "sources/loop_plan.h", "sources/fmi2_layer.c"} <= members


def test_fig6_equals_gauss_seidel_master(loop, native_dir):
    name, path, _ = loop
    spec = LOOPS[name]
    result = simulate_fmu(str(path), stop_time=STOP, step_size=H, output_interval=H,
                          input=_fig6_signals(spec.inputs, STOP, H), output=list(spec.outputs))
    runs = {mode: _master(native_dir, name, STOP, H, mode) for mode in ("gauss-seidel", "jacobi")}
    gs = runs["gauss-seidel"]
    assert len(result) == len(gs) and np.allclose(result["time"], gs["time"], rtol=0, atol=1e-9)
    errors = {n: float(np.max(np.abs(result[n] - gs[source])))
              for n, source in spec.outputs.items()}
    assert max(errors.values()) <= TOLERANCE, errors
    assert np.ptp(gs["plant.y2"]) > 0.01                      # the disturbance is felt
    assert np.max(np.abs(result["y2"] - runs["jacobi"]["plant.y2"])) > 1e-5   # not Jacobi


@pytest.mark.parametrize("step", [0.05, 0.3])
def test_any_step_equals_the_master_at_that_step(loop, native_dir, step):
    """The flag says any step: a run at 0.05 s or 0.3 s is the master's at that step."""
    name, path, _ = loop
    spec = LOOPS[name]
    stop = 60.0
    result = simulate_fmu(str(path), stop_time=stop, step_size=step, output_interval=step,
                          input=_fig6_signals(spec.inputs, stop, step), output=list(spec.outputs))
    gs = _master(native_dir, name, stop, step)
    assert len(result) == len(gs)
    assert max(float(np.max(np.abs(result[n] - gs[s])))
               for n, s in spec.outputs.items()) <= TOLERANCE


def test_a_last_step_off_the_grid_runs(loop):
    """Issue 18's case: stop 0.25 s, output interval 0.1 s, so the last step is 0.05 s."""
    name, path, _ = loop
    result = simulate_fmu(str(path), stop_time=0.25, output_interval=0.1)
    assert result["time"][-1] == pytest.approx(0.25, abs=1e-12)
    assert np.all(np.isfinite(result["y1"]))


def test_an_error_reaches_the_host_with_error_status_and_names_the_block(loop):
    """A block's refusal is the loop's fmi2Error, logged at error level with the block's
    name; a refused step changes nothing."""
    name, path, unzipdir = loop
    bad, good = Opened(path, unzipdir, "bad", True), Opened(path, unzipdir, "good", True)
    try:
        with pytest.raises(FMICallException):
            bad.start(0.0, {"alpha1": -1.0})               # refused by idob1
        errors = bad.texts(3)
        assert any("idob1" in text and "alpha" in text for text in errors), bad.messages
        good.start(0.0)
        good.fmu.doStep(0.0, H)
        before = good.get(*LOOPS[name].outputs)
        with pytest.raises(FMICallException):
            good.fmu.doStep(H, -H)                         # h <= 0
        assert good.texts(3) and good.get(*LOOPS[name].outputs) == before
        good.fmu.doStep(H, H)
        assert np.all(np.isfinite(good.get(*LOOPS[name].outputs)))
    finally:
        bad.close()
        good.close()


def test_parameters_reach_the_blocks_and_tune_between_steps(loop):
    """alpha1 set before the start is idob1's alpha (d_hat1 changes); a tunable parameter
    (the Excitation's noise) tuned in step mode changes the run from then on only."""
    name, path, unzipdir = loop
    runs = []
    for start, tuned in (({}, None), ({"alpha1": 5.0}, None), ({}, 0.02)):
        o = Opened(path, unzipdir, name="loop")
        try:
            o.start(0.0, start)
            rows = []
            for k in range(400):
                if tuned is not None and k == 200:
                    o.set(n1_noise_std=tuned)
                o.set(d_in1=0.1)
                o.fmu.doStep(k * H, H)
                rows.append(o.get(*LOOPS[name].outputs))
            runs.append(np.array(rows))
        finally:
            o.close()
    d_hat1 = list(LOOPS[name].outputs).index("d_hat1")
    assert np.max(np.abs(runs[0][:, d_hat1] - runs[1][:, d_hat1])) > 1e-4
    assert np.array_equal(runs[2][:200], runs[0][:200])          # tuned only from then on
    assert np.max(np.abs(runs[2][200:] - runs[0][200:])) > 1e-6


def test_a_state_restored_into_a_fresh_instance_replays_bit_for_bit(loop):
    name, path, unzipdir = loop
    first, fresh = (Opened(path, unzipdir, name=n) for n in ("first", "fresh"))
    try:
        first.start(0.0)

        def advance(o, k_from, k_to):
            rows = []
            for k in range(k_from, k_to):
                o.set(d_in1=0.1 * np.sin(0.01 * k * H), r1=0.01 * (k > 50))
                o.fmu.doStep(k * H, H)
                rows.append(o.get(*LOOPS[name].outputs))
            return rows
        advance(first, 0, 200)
        data = first.fmu.serializeFMUstate(first.fmu.getFMUstate())
        original = advance(first, 200, 300)
        fresh.fmu.setFMUstate(fresh.fmu.deSerializeFMUstate(data))
        assert advance(fresh, 200, 300) == original
    finally:
        first.close()
        fresh.close()
