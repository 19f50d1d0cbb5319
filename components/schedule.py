"""Gauss-Seidel evaluation order from feedthrough dependencies (DESIGN section 8).

The variables of a system form a graph: a connection leads from a source
output to a target input, and a direct feedthrough leads from an input to
each output of the same instance that depends on it. A topological order of
that graph says when to read each output and when to set each input at a
communication point; a cycle is an algebraic loop, reported by the
variables on it. Consecutive reads (or writes) of one instance are merged
into one action. Standard library only.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import Mapping, Sequence

from .runtime.errors import AlgebraicLoopError

__all__ = ["AlgebraicLoopError", "Action", "gauss_seidel_schedule"]


@dataclass(frozen=True)
class Action:
    """Read outputs (``kind == "get"``) or set inputs (``"set"``) of one instance.

    For ``"set"`` actions ``sources[k]`` is the ``"instance.output"`` feeding
    ``variables[k]``.
    """

    kind: str
    instance: str
    variables: tuple[str, ...]
    sources: tuple[str, ...] = ()


def gauss_seidel_schedule(instances: Sequence[str],
                          outputs: Mapping[str, Mapping[str, Sequence[str]]],
                          inputs: Mapping[str, Sequence[str]],
                          connections: Sequence[tuple[str, str]]) -> list[Action]:
    """The order of reads and writes at one communication point.

    Parameters
    ----------
    instances : sequence of str
        Instance names; their order breaks ties.
    outputs : mapping
        instance -> {output name: inputs it depends on at the same instant}.
    inputs : mapping
        instance -> input names.
    connections : sequence of (str, str)
        ``("source.output", "target.input")`` pairs.

    Returns
    -------
    list of Action

    Raises
    ------
    AlgebraicLoopError
        If the outputs and inputs form a cycle.
    ValueError
        If a connection names an unknown variable or an input is fed twice.
    """
    rank = {}
    for i, inst in enumerate(instances):
        names = list(inputs.get(inst, ())) + list(outputs.get(inst, {}))
        for j, name in enumerate(names):
            rank[f"{inst}.{name}"] = (i, j)
    successors: dict[str, list[str]] = {node: [] for node in rank}
    indegree = dict.fromkeys(rank, 0)
    source_of = {}
    for source, target in connections:
        for node, role in ((source, "source"), (target, "target")):
            if node not in rank:
                raise ValueError(f"connection {source} -> {target}: unknown "
                                 f"{role} variable {node}")
        if target in source_of:
            raise ValueError(f"input {target} is fed by both {source_of[target]} "
                             f"and {source}")
        source_of[target] = source
        successors[source].append(target)
        indegree[target] += 1
    for inst in instances:
        for out, deps in outputs.get(inst, {}).items():
            for dep in deps:
                node = f"{inst}.{dep}"
                if node not in rank:
                    raise ValueError(f"{inst}.{out} depends on unknown input {dep}")
                successors[node].append(f"{inst}.{out}")
                indegree[f"{inst}.{out}"] += 1
    heap = [(rank[n], n) for n, d in indegree.items() if d == 0]
    heapq.heapify(heap)
    order = []
    while heap:
        _, node = heapq.heappop(heap)
        order.append(node)
        for nxt in successors[node]:
            indegree[nxt] -= 1
            if indegree[nxt] == 0:
                heapq.heappush(heap, (rank[nxt], nxt))
    if len(order) < len(rank):
        raise AlgebraicLoopError(_find_cycle(
            {n for n, d in indegree.items() if d > 0}, successors))
    return _actions(instances, outputs, inputs, order, source_of)


def _actions(instances, outputs, inputs, order, source_of) -> list[Action]:
    # reads in topological order; each input is set just before the first
    # read that needs it, and every other connected input at the end, so
    # that one instance's writes stay together
    output_nodes = {f"{inst}.{out}": (inst, out) for inst in instances
                    for out in outputs.get(inst, {})}
    groups: list[tuple[str, list[str]]] = []
    for node in order:
        if node in output_nodes:
            inst, out = output_nodes[node]
            if groups and groups[-1][0] == inst:
                groups[-1][1].append(out)
            else:
                groups.append((inst, [out]))
    done: set[str] = set()
    actions: list[Action] = []

    def write(inst, names):
        todo = [n for n in inputs.get(inst, ()) if n in names
                and f"{inst}.{n}" in source_of and f"{inst}.{n}" not in done]
        if todo:
            done.update(f"{inst}.{n}" for n in todo)
            actions.append(Action("set", inst, tuple(todo),
                                  tuple(source_of[f"{inst}.{n}"] for n in todo)))

    for inst, outs in groups:
        write(inst, {dep for out in outs for dep in outputs[inst][out]})
        actions.append(Action("get", inst, tuple(outs)))
    for inst in instances:
        write(inst, set(inputs.get(inst, ())))
    return actions


def _find_cycle(remaining: set[str], successors: Mapping[str, list[str]]) -> list[str]:
    # every node left by Kahn's algorithm has a predecessor that is left too,
    # so walking backwards must close a cycle
    predecessors: dict[str, list[str]] = {n: [] for n in remaining}
    for node in remaining:
        for nxt in successors[node]:
            if nxt in remaining:
                predecessors[nxt].append(node)
    node = min(remaining)
    path, seen = [node], {node: 0}
    while True:
        node = min(predecessors[node])
        if node in seen:
            cycle = path[seen[node]:]
            cycle.reverse()
            first = cycle.index(min(cycle))
            cycle = cycle[first:] + cycle[:first]
            return cycle + [cycle[0]]
        seen[node] = len(path)
        path.append(node)
