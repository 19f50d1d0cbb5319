"""Exact sampled-loop analysis of IDOB-MPC against the reference simulator (issue 11 item 4).

The unconstrained MPC is linear, so the analysis model propagated from the
zero state must reproduce the reference simulator's trajectories to
round-off, stable or not, with the Idobs on or off; the shared plant + Idob
part is checked the same way through the fuzzy loop with ``GU = 0``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.analysis import mpc_loop
from components.analysis.inner_loop import EXOGENOUS, SIGNALS
from components.analysis.mpc_loop import MpcLoopModel, mpc_feedback
from components.analysis.sampled_loop import LoopModel
from components.reference import simulate as reference
from components.runtime.mpc import Mpc
from components.runtime.mpc_design import design_mpc
from components.system import FUZZY_LOOP, MPC_LOOP, loop_parameters

#: analysis signal -> the reference simulator's variable (u0: the outer loop's, below)
RECORDED = {"y1": "plant.y1", "y2": "plant.y2", "u1": "idob1.u", "u2": "idob2.u",
            "d_hat1": "idob1.d_hat", "d_hat2": "idob2.d_hat"}
MPC_U0 = {"u01": "mpc.u01", "u02": "mpc.u02"}
FUZZY_U0 = {"u01": "fuzzy1.u0", "u02": "fuzzy2.u0"}
# set-point steps, output steps (off the sample instants), a noise step and noise
EXCITATION = {"r1_step_amplitude": 0.05, "r1_step_time": 10.0,
              "r2_step_amplitude": -0.02, "r2_step_time": 202.0,
              "d_out1_step_amplitude": 0.1, "d_out1_step_time": 50.0,
              "d_out2_step_amplitude": -0.07, "d_out2_step_time": 123.4,
              "n1_step_amplitude": 0.01, "n1_step_time": 301.0, "n2_noise_std": 0.002}


def compare(model, topology, parameters, step, stop, u0_names):
    """Largest |analysis - reference| of every signal, relative to max(1, its size)."""
    names = {**RECORDED, **u0_names}
    record = list(names.values()) + [f"excitation.{n}" for n in EXOGENOUS]
    run = reference(parameters, step, stop, record=record, topology=topology)
    exogenous = np.column_stack([run[f"excitation.{n}"] for n in EXOGENOUS])
    signals = model.response(exogenous)
    errors = {}
    for k, name in enumerate(SIGNALS):
        simulated = run[names[name]]
        errors[name] = float(np.max(np.abs(signals[:, k] - simulated))
                             / max(1.0, np.max(np.abs(simulated))))
    return errors, run


# (alpha, Idobs enabled, step): stable, growing, MPC alone, another step (T/H = 10)
MPC_CASES = [(20.0, True, 0.1), (6.0, True, 0.1), (20.0, False, 0.1), (10.0, True, 0.5)]


@pytest.mark.parametrize("alpha, enabled, step", MPC_CASES,
                         ids=["stable", "growing", "mpc-alone", "step-0.5"])
def test_mpc_loop_model_reproduces_the_reference_simulator(alpha, enabled, step):
    model = MpcLoopModel((alpha, alpha), step, idob_enabled=enabled)
    parameters = loop_parameters(alpha=(alpha, alpha), idob_enabled=enabled,
                                 excitation=EXCITATION, topology=MPC_LOOP)
    errors, run = compare(model, MPC_LOOP, parameters, step, 400.0, MPC_U0)
    assert max(errors.values()) <= 1e-9, errors
    assert np.ptp(run["mpc.u01"]) > 1e-3 and np.ptp(run["plant.y2"]) > 1e-3   # not trivial
    growing = mpc_loop.spectral_radius((alpha, alpha), step, idob_enabled=enabled) > 1.0
    assert growing == (np.max(np.abs(run["plant.y1"])) > 1.0)     # 10 x the largest step


def test_fuzzy_loop_model_reproduces_the_reference_simulator_with_u0_fixed():
    """The shared plant + Idob part through the other outer loop (GU = 0: u0 = 0 exactly)."""
    gains = {1: (1.0, 1.0, 0.0), 2: (1.0, 1.0, 0.0)}
    model = LoopModel((8.0, 8.0), 0.1)
    assert model.fuzzy is None
    parameters = loop_parameters(alpha=(8.0, 8.0), gains=gains, excitation=EXCITATION)
    errors, run = compare(model, FUZZY_LOOP, parameters, 0.1, 300.0, FUZZY_U0)
    assert max(errors.values()) <= 1e-9, errors
    assert np.ptp(run["idob1.u"]) > 1e-3 and np.ptp(run["plant.y2"]) > 1e-3


def test_mpc_feedback_is_the_blocks_first_move():
    """du = E (r - y) - G past equals the block's plan for arbitrary past moves."""
    design = design_mpc()
    block = Mpc(design)
    rng = np.random.default_rng(1)
    past = rng.normal(size=(design.settle, 2))
    state = block.to_state()
    state["past_moves"] = past.tolist()
    block.from_state(state)
    inputs = [0.3, -0.2, 0.05, 0.4]
    moves, _ = block.plan(inputs)
    error_gain, memory_gain = mpc_feedback(design)
    mine = error_gain @ np.subtract(inputs[:2], inputs[2:]) - memory_gain @ past.ravel()
    assert mine == pytest.approx(moves[0], abs=1e-12)
    assert memory_gain.shape == (2, 2 * design.settle)


def test_mpc_alone_is_stable():
    """(The Idobs destabilising it at alpha = 6 is the "growing" case above.)"""
    assert mpc_loop.mpc_alone_spectral_radius() < 1.0


@pytest.mark.parametrize("call, error, message", [
    (lambda: MpcLoopModel((20.0, 20.0), 0.3), ValueError, "MPC sample_time 5.0 must be a "
                                                           "multiple of the step 0.3"),
    (lambda: MpcLoopModel((20.0, 20.0), design="mpc"), TypeError, "must be an MpcDesign"),
    (lambda: MpcLoopModel((20.0, 20.0)).response(np.zeros((3, 4))), ValueError,
     r"shape \(steps, 6\)"),
])
def test_mpc_loop_model_refuses_bad_arguments(call, error, message):
    with pytest.raises(error, match=message):
        call()


@pytest.mark.slow
def test_predicted_mpc_bound_separates_decaying_and_growing_runs(mpc_predicted_alpha_min):
    """One grid step (1.25) either side of the bound: small output steps grow, or decay.

    The bound is ``mpc_loop.predicted_alpha_min(0.1)`` (a session fixture: the alpha sweep's
    test checks it too). 1000 s suffice: the radius per MPC period (5 s) is 1.039 or 0.961
    there, a factor of about 2 per 100 s, so in the last 200 s the growing run has reached
    about 4 (400 x the 1e-2 it must pass) and the decaying one about 1.5e-5 (its transient
    never reaches 1e-2 at all).
    """
    predicted = mpc_predicted_alpha_min
    small = {"d_out1_step_amplitude": 1e-3, "d_out1_step_time": 50.0,
             "d_out2_step_amplitude": 1e-3, "d_out2_step_time": 50.0}
    for alpha, grows in ((predicted / 1.25, True), (predicted * 1.25, False)):
        assert (mpc_loop.spectral_radius((alpha, alpha)) > 1.0) == grows
        run = reference(loop_parameters(alpha=(alpha, alpha), excitation=small,
                                        topology=MPC_LOOP),
                        0.1, 1000.0, record=["plant.y1", "plant.y2"], topology=MPC_LOOP)
        tail = max(np.max(np.abs(run[y][-2000:])) for y in ("plant.y1", "plant.y2"))
        assert (tail > 1e-2) == grows, (alpha, tail)
        assert math.isfinite(tail)


def test_the_mpc_model_of_the_loop_is_the_nominal_plant_given():
    """DESIGN 13: the MPC's model is the nominal plant. For another plant (Wood-Berry) the
    loop's MPC is designed on it, not on the grinding circuit (which put its IDOB-MPC bound
    at about 3,900 s); for the paper's plant nothing changes."""
    import numpy as np

    from components.analysis.mpc_loop import MpcLoopModel
    from components.plant_file import PLANTS, load_plant
    from components.runtime.mpc_design import design_mpc
    from components.runtime.plant import NOMINAL
    column = load_plant(PLANTS / "wood_berry.toml").paper_parameters()
    loop = MpcLoopModel((1.0, 1.0), plant=column, nominal=column)
    assert np.array_equal(loop.design.gain, design_mpc(column).gain)
    assert not np.array_equal(loop.design.gain, design_mpc(NOMINAL).gain)
    assert np.array_equal(MpcLoopModel((20.0, 20.0)).design.gain, design_mpc(NOMINAL).gain)
