"""The closed loops as one block each: the loop FMUs' interface tables and stepping plans.

A loop FMU (``IdobFuzzyLoop``, ``IdobMpcLoop``) holds the instances of a topology of
:mod:`components.system` and shows a few of their variables (:class:`LoopSpec`):

- its inputs drive instance inputs (``r1`` the set point of loop 1, ``d_in1`` ... the
  disturbances), replacing the connections from the Excitation into them; the
  Excitation stays inside as the loop's sensor noise;
- its outputs read instance outputs (``y1, y2``, the Idobs' ``u`` and ``d_hat``);
- its parameters set instance parameters (``alpha1`` is ``idob1.alpha``); every other
  instance parameter keeps the value of :func:`components.system.loop_parameters`.

Everything else is derived from the instances' interface tables, once, here:
:func:`loop_interface` is the loop's own table (an output depends on the loop inputs it
reaches through same-instant feedthrough; a parameter is tunable if its instance
parameter is), from which the modelDescription and the C header are generated as for
any native block, and :func:`loop_plan` is what the native loop model
(``components/native/loop.c``) steps by: the instances in an order in which every
feedthrough input's source comes first, each one's parameter vector and the source of
each of its inputs. At each communication point the model evaluates every instance in
that order (a non-feedthrough input is not read by the evaluation), then gives every
instance its inputs from those outputs and steps it: the master's Gauss-Seidel mode
(:mod:`components.schedule`), for any step size. FMU-free and standard library only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from .runtime.interface import Interface, Parameter, Port
from .runtime.plant import FIELDS
from .system import COMPONENTS, FUZZY_LOOP, MPC_LOOP, Topology, loop_parameters

__all__ = ["LoopSpec", "LoopPlan", "LOOPS", "IDOB_MPC_ALPHA", "kept_connections",
           "loop_interface", "loop_plan"]

#: the alpha ``recommend_alpha(outer="mpc", equal=True)`` gives for the IDOB-MPC loop (one
#: alpha for both loops: 1.5 x its predicted bound 14.97 s = 22.47 s), rounded up to two
#: significant digits; tests/test_schemes.py checks it
IDOB_MPC_ALPHA = 23.0


@dataclass(frozen=True)
class LoopSpec:
    """What a loop FMU holds and shows.

    Attributes
    ----------
    name : str
        Model name of the FMU.
    description : str
    topology : Topology
        Its instances and connections.
    values : mapping
        Instance -> parameter values (:func:`components.system.loop_parameters`): the
        instances' parameters, and the loop parameters' defaults.
    inputs : mapping
        Loop input -> the ``"instance.input"`` names it drives.
    outputs : mapping
        Loop output -> the ``"instance.output"`` it reads.
    parameters : mapping
        Loop parameter -> the ``"instance.parameter"`` it sets.
    """

    name: str
    description: str
    topology: Topology
    values: Mapping[str, Mapping]
    inputs: Mapping[str, tuple[str, ...]]
    outputs: Mapping[str, str]
    parameters: Mapping[str, str]


@dataclass(frozen=True)
class LoopPlan:
    """How the loop model steps (:func:`loop_plan`).

    Attributes
    ----------
    order : tuple of str
        The instances, each after the sources of its feedthrough inputs.
    kinds : dict
        Instance -> component type.
    vectors : dict
        Instance -> its parameter values in its table's order.
    settings : dict
        Instance -> ``((index in its vector, loop parameter index), ...)``.
    sources : dict
        Instance -> one source per input: ``("input", loop input index)``,
        ``("output", instance, output index)`` or ``("start", 0)`` (unconnected).
    outputs : tuple
        Per loop output, ``(instance, output index)``.
    """

    order: tuple[str, ...]
    kinds: dict
    vectors: dict
    settings: dict
    sources: dict
    outputs: tuple


def _split(path: str) -> tuple[str, str]:
    instance, _, variable = path.partition(".")
    return instance, variable


def kept_connections(spec: LoopSpec) -> list[tuple[str, str]]:
    """The topology's connections whose target no loop input drives."""
    driven = {target for targets in spec.inputs.values() for target in targets}
    return [(s, t) for s, t in spec.topology.connections if t not in driven]


def _feeding(spec: LoopSpec) -> dict[tuple[str, str], set[str]]:
    """(instance, output) -> the loop inputs it depends on at the same instant."""
    table = {n: COMPONENTS[k] for n, k in spec.topology.instances.items()}
    into = {_split(t): _split(s) for s, t in kept_connections(spec)}
    from_loop = {_split(t): name for name, targets in spec.inputs.items() for t in targets}
    memo: dict = {}

    def reach(instance, output, seen=()):
        key = (instance, output)
        if key in seen:
            raise ValueError(f"{spec.name}: an algebraic loop through {instance}.{output}")
        if key not in memo:
            port = next(p for p in table[instance].outputs if p.name == output)
            found = set()
            for name in port.depends_on:
                if (instance, name) in from_loop:
                    found.add(from_loop[(instance, name)])
                elif (instance, name) in into:
                    found |= reach(*into[(instance, name)], seen + (key,))
            memo[key] = found
        return memo[key]
    return {(n, p.name): reach(n, p.name) for n in table for p in table[n].outputs}


def loop_interface(spec: LoopSpec) -> Interface:
    """The loop's interface table (see the module docstring)."""
    table = {n: COMPONENTS[k] for n, k in spec.topology.instances.items()}
    feeding = _feeding(spec)

    def port(path):
        instance, name = _split(path)
        return next(p for p in table[instance].inputs + table[instance].outputs
                    if p.name == name)
    inputs = tuple(Port(name, f"to {', '.join(targets)}: {port(targets[0]).description}")
                   for name, targets in spec.inputs.items())
    order = list(spec.inputs)
    outputs = tuple(Port(name, f"{source}: {port(source).description}",
                         tuple(sorted(feeding[_split(source)], key=order.index)))
                    for name, source in spec.outputs.items())
    parameters = []
    for name, target in spec.parameters.items():
        instance, inner = _split(target)
        p = table[instance].parameter(inner)
        default = p.kind(spec.values.get(instance, {}).get(inner, p.default))
        parameters.append(Parameter(name, default, f"{target}: {p.description}", p.tunable,
                                    p.minimum, p.maximum))
    return Interface(spec.name, spec.description, inputs, outputs, tuple(parameters))


def loop_plan(spec: LoopSpec) -> LoopPlan:
    """The order, parameter vectors and input sources the loop model steps by."""
    instances = spec.topology.instances
    table = {n: COMPONENTS[k] for n, k in instances.items()}
    into = {_split(t): _split(s) for s, t in kept_connections(spec)}
    loop_inputs = {_split(t): k for k, targets in enumerate(spec.inputs.values())
                   for t in targets}
    order: list[str] = []
    while len(order) < len(instances):         # every feedthrough input's source first
        ready = [n for n in instances if n not in order and all(
            into.get((n, i), (None,))[0] in (None, *order) for p in table[n].outputs
            for i in p.depends_on)]
        if not ready:
            raise ValueError(f"{spec.name}: the instances' feedthrough forms a loop")
        order.append(ready[0])
    vectors = {n: tuple(float(spec.values.get(n, {}).get(p.name, p.default))
                        for p in table[n].parameters) for n in instances}
    names = list(spec.parameters)
    settings = {n: tuple((next(j for j, p in enumerate(table[n].parameters) if p.name == inner),
                          names.index(loop_name))
                         for loop_name, target in spec.parameters.items()
                         for instance, inner in [_split(target)] if instance == n)
                for n in instances}
    sources = {}
    for n in instances:
        row = []
        for p in table[n].inputs:
            if (n, p.name) in loop_inputs:
                row.append(("input", loop_inputs[(n, p.name)]))
            elif (n, p.name) in into:
                source, output = into[(n, p.name)]
                row.append(("output", source, table[source].output_names.index(output)))
            else:
                row.append(("start", 0))
        sources[n] = tuple(row)
    outputs = tuple((i, table[i].output_names.index(o))
                    for i, o in map(_split, spec.outputs.values()))
    return LoopPlan(tuple(order), dict(instances), vectors, settings, sources, outputs)


def _idob_parameters(values) -> dict[str, str]:
    out = {f"alpha{i}": f"idob{i}.alpha" for i in (1, 2)}
    for i in (1, 2):
        for field in FIELDS:
            out[f"nominal_g{i}{i}_{field}"] = f"idob{i}.{field}"
    return out


_DISTURBANCES = {f"{d}{i}": (f"plant.{d}{i}",) for d in ("d_in", "d_out") for i in (1, 2)}
_OUTPUTS = {"y1": "plant.y1", "y2": "plant.y2", "u1": "idob1.u", "u2": "idob2.u",
            "d_hat1": "idob1.d_hat", "d_hat2": "idob2.d_hat"}
_NOISE = {f"n{i}_noise_std": f"excitation.n{i}_noise_std" for i in (1, 2)}

_FUZZY_VALUES = loop_parameters()
FUZZY = LoopSpec(
    "IdobFuzzyLoop", "The IDOB-FUZZY closed loop of the grinding circuit (six native blocks "
    "in one FMU)", FUZZY_LOOP, _FUZZY_VALUES,
    {"r1": ("fuzzy1.r",), "r2": ("fuzzy2.r",), **_DISTURBANCES}, _OUTPUTS,
    {**{f"alpha{i}": f"idob{i}.alpha" for i in (1, 2)},
     **{f"{g}{i}": f"fuzzy{i}.{g}" for i in (1, 2) for g in ("GE", "GCE", "GU")},
     **{k: v for k, v in _idob_parameters(_FUZZY_VALUES).items() if k.startswith("nominal")},
     **_NOISE})
_MPC_VALUES = loop_parameters(alpha=(IDOB_MPC_ALPHA, IDOB_MPC_ALPHA), topology=MPC_LOOP)
MPC = LoopSpec(
    "IdobMpcLoop", "The IDOB-MPC closed loop of the grinding circuit (five native blocks "
    "in one FMU)", MPC_LOOP, _MPC_VALUES,
    {"r1": ("mpc.r1",), "r2": ("mpc.r2",), **_DISTURBANCES}, _OUTPUTS,
    {**_idob_parameters(_MPC_VALUES),
     **{n: f"mpc.{n}" for n in ("u_min", "u_max", "du_max")}, **_NOISE})
#: model name -> loop
LOOPS = {spec.name: spec for spec in (FUZZY, MPC)}
