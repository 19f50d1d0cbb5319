"""Reference simulator: the closed loop in plain Python, no FMI.

``python -m components.reference`` runs the paper's Fig. 6 case with the
default alpha and fuzzy gains and prints the IAE of IDOB-FUZZY and FUZZY.

It runs the core blocks of the loop (:mod:`components.system`) with the
Gauss-Seidel semantics of DESIGN section 8: at every communication point
``t_k = t_start + k*H`` outputs are read and inputs set in the topological
order of the feedthrough graph, then every block steps over ``[t_k, t_k + H]``.
The co-simulation master is checked against it, and it is the speed floor.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from .runtime.errors import SimulationError
from .plan import execute
from .runtime.timing import number_of_steps
from .schedule import gauss_seidel_schedule
from .system import BLOCK_TYPES as BLOCKS
from .system import COMPONENTS, FUZZY_LOOP, Topology

__all__ = ["BLOCKS", "simulate", "fig6_iae"]

def simulate(parameters: Mapping[str, Mapping] | None = None,
             step_size: float = 0.1, stop_time: float = 1500.0,
             start_time: float = 0.0, record: Sequence[str] | None = None,
             topology: Topology = FUZZY_LOOP) -> np.ndarray:
    """Run the closed loop and record it at every communication point.

    Parameters
    ----------
    parameters : mapping, optional
        instance -> {parameter: value}, e.g. from
        :func:`components.system.loop_parameters`.
    step_size : float
        Communication step H in s.
    stop_time, start_time : float
        The run covers ``[start_time, stop_time]``.
    record : sequence of str, optional
        ``"instance.variable"`` names (outputs or inputs); every output of
        every instance by default.
    topology : Topology
        The loop (:data:`components.system.FUZZY_LOOP` by default).

    Returns
    -------
    ndarray
        Structured array with a ``time`` field first, then one field per
        recorded variable, one row per communication point.

    Raises
    ------
    SimulationError
        If a block fails; its ``results`` hold the rows before the failure.
    SimulationInterrupted
        On Ctrl-C; its ``results`` hold the rows so far.
    ValueError
        For an invalid parameter, step or variable name (before running).
    """
    parameters = parameters or {}
    unknown = set(parameters) - set(topology.instances)
    if unknown:
        raise ValueError(f"unknown instances {sorted(unknown)}")
    if topology.fmus:
        raise ValueError(f"topology {topology.name}: the reference simulator runs our core "
                         f"blocks only, not the FMUs of {sorted(topology.fmus)}; run it on "
                         "the FMPy master")
    steps = number_of_steps(start_time, stop_time, step_size)
    names = list(topology.instances)
    blocks = [BLOCKS[topology.instances[n]].from_parameters(parameters.get(n), start_time)
              for n in names]
    interfaces = [COMPONENTS[topology.instances[n]] for n in names]
    schedule = gauss_seidel_schedule(
        names,
        {n: {p.name: p.depends_on for p in itf.outputs} for n, itf in zip(names, interfaces)},
        {n: itf.input_names for n, itf in zip(names, interfaces)},
        topology.connections)

    # one flat value table: every output and input of every instance
    slot = {}
    for n, itf in zip(names, interfaces):
        for var in itf.input_names + itf.output_names:
            slot[f"{n}.{var}"] = len(slot)
    values = [0.0] * len(slot)
    index = {n: i for i, n in enumerate(names)}
    input_slots = [[slot[f"{n}.{v}"] for v in itf.input_names]
                   for n, itf in zip(names, interfaces)]
    plan = []
    for action in schedule:
        i = index[action.instance]
        if action.kind == "get":
            itf = interfaces[i]
            wanted = [itf.output_names.index(v) for v in action.variables]
            plan.append((True, i, [(k, slot[f"{action.instance}.{itf.output_names[k]}"])
                                   for k in wanted]))
        else:
            plan.append((False, i, [(slot[s], slot[f"{action.instance}.{v}"])
                                    for s, v in zip(action.sources, action.variables)]))
    record = list(record) if record is not None else [
        f"{n}.{v}" for n, itf in zip(names, interfaces) for v in itf.output_names]
    missing = [r for r in record if r not in slot]
    if missing:
        raise ValueError(f"cannot record unknown variables {missing}")
    record_slots = [slot[r] for r in record]
    evaluated = [None] * len(blocks)

    def propagate(k, t):
        for is_get, i, pairs in plan:
            if is_get:
                outputs = evaluated[i] = blocks[i].evaluate([values[s] for s in input_slots[i]])
                for out_index, target in pairs:
                    values[target] = outputs[out_index]
            else:
                for source, target in pairs:
                    values[target] = values[source]

    def read(row):
        row[1:] = [values[s] for s in record_slots]

    def advance(t, h):
        for i, block in enumerate(blocks):
            # the outputs just evaluated are those of these inputs: the block reuses them
            block.do_step(t, h, [values[s] for s in input_slots[i]], evaluated[i])

    def failure(error, t, partial):
        if not isinstance(error, (ValueError, ArithmeticError)):
            return error
        return SimulationError(f"reference simulation failed at t = {t}: {error}", partial)

    return execute(steps, start_time, step_size, record, propagate, read, advance,
                   failure=failure)


def fig6_iae(step_size: float = 0.1, stop_time: float = 1500.0) -> dict:
    """IAE of y1 and y2 for IDOB-FUZZY and FUZZY in the Fig. 6 case (defaults)."""
    from .metrics import iae, peak_deviation
    from .system import FIG6_EXCITATION, loop_parameters
    out = {}
    for scheme, enabled in (("IDOB-FUZZY", True), ("FUZZY", False)):
        run = simulate(loop_parameters(idob_enabled=enabled, excitation=FIG6_EXCITATION),
                       step_size, stop_time, record=["plant.y1", "plant.y2"])
        out[scheme] = {f"y{i}": {"IAE": iae(run["time"], run[f"plant.y{i}"]),
                                 "peak": peak_deviation(run[f"plant.y{i}"])} for i in (1, 2)}
    return out


def main() -> int:
    from .runtime.fuzzy_pi import DEFAULT_GAINS
    from .runtime.idob import DEFAULT_ALPHA
    print(f"Fig. 6 case, reference simulator, H = 0.1 s, 1500 s, alpha = {DEFAULT_ALPHA:g} s, "
          f"fuzzy gains (GE, GCE, GU) {DEFAULT_GAINS[1]} / {DEFAULT_GAINS[2]}")
    for scheme, values in fig6_iae().items():
        print(f"{scheme:>10}: IAE y1 = {values['y1']['IAE']:.4g}, IAE y2 = "
              f"{values['y2']['IAE']:.4g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
