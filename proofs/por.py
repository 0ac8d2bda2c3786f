"""Partial-order reduction of the explicit-state search by sleep sets (`--reduction sleep`).

What it prunes.  Sleep sets prune *transitions*, never states: in a state u the search skips
the steps of its sleep set Z(u), each of which leads, by a chain of commuting diamonds, to a
path the search explores anyway.  A step t explored in u puts into the sleep set of t(u) every
step of Z(u), and every step explored in u before t, that is independent of t in u
(model/independence.py: different agents, disjoint footprints, neither disturbs the
`achieved` monitor).  Global steps (advance_time, end_scenario) are dependent with every step,
so time advance clears every sleep set.

Why every state is still visited at its BFS depth.  Only edges into a state first reached
at the next level (edges of shortest paths: the DAG G* of the full graph) give sleep sets; a
state's sleep set is the intersection over all its explored in-edges of G*, all of which are
explored (level k − 1 is done) before the state is expanded.  G* is closed under the diamonds
(swapping two independent steps of a shortest path gives a shortest path), and on an acyclic
graph sleep sets intersected over a state's in-edges visit every state (Godefroid 1996, ch. 5,
where a state revisited with a smaller sleep set is expanded again; within G* no state is
revisited after its expansion): every shortest path has an explored one of the same length to
the same state.  Steps explored into older states enter no sleep set, which only keeps sleep
sets smaller.  So the reduced search reaches
exactly the states of the full one, each at its depth; a transition it skips either leads to
an older state (no G* edge) or is covered.  tests/test_por.py compares the per-depth state
sets of the two searches.

Why every property gets the same verdict at the same depth.
- State claims (deadlock_freedom, promise_graph_acyclic, resources_held_exclusively, the state
  part of timeout_soundness) are judged on the states, which are the same.
- Step claims (lifecycle_legal, promises_kept, promises_achieved, the step part of
  timeout_soundness) are judged on the explored edges.  A skipped edge (u, t) has an explored
  edge (u′, t) at a depth no larger, with u reached from u′ by steps independent of t, which
  write nothing t reads.  Every step claim on an agent step reads only what the step reads
  (complete_goal's footprint includes its promises' facts for that), so it judges both edges
  alike; on a global step nothing is skipped.  So the first violation is at the same depth.
- The counterexample is the shortest path in the explored graph, replayed on the executive
  like the full search's; "proved" needs the same z3 certificate over the same visited states.
Liveness (goals_finish, waits_end, no_livelock) is a lasso search in another engine: the
reduction is refused there (cli/main.py), as it is for systems that offer no independence.
"""
from __future__ import annotations

import time
from typing import Any

import networkx as nx

from promisecheck.model.errors import InputError

REDUCTIONS = ("none", "sleep")
SOUND_FOR = ("deadlock_freedom", "promise_graph_acyclic", "timeout_soundness",
             "resources_held_exclusively", "lifecycle_legal", "promises_kept",
             "promises_achieved")
"""The properties the reduced search decides as the full one does (the seven safety claims)."""


def require_independence(system: Any) -> None:
    """The system must list enabled steps, apply one, and say which commute."""
    missing = [m for m in ("enabled", "apply", "independence") if not hasattr(system, m)]
    if missing:
        raise InputError(f"--reduction sleep needs a system with {', '.join(missing)} "
                         "(a scenario's executive has them)", source="explore")


def sleep_level(system: Any, graph: nx.DiGraph, front: list, sleep: dict, max_states: int,
                budget: float | None, start: float, stats: dict) -> tuple | str:
    """One BFS level with sleep sets: (new states, edges, their sleep sets), or the reason a
    limit stopped it ("time" or "states").  `stats` counts "transitions" (steps applied) and
    "pruned" (steps skipped)."""
    new: dict[Any, frozenset | None] = {}
    edges: dict[tuple, list] = {}
    for u in front:
        if budget is not None and time.monotonic() - start > budget:
            return "time"
        steps = system.enabled(u)
        enabled = set(steps)
        indep = system.independence(u)
        asleep = sleep.get(u, frozenset())
        done: list = []                   # steps explored in u along an edge of G*
        for t in steps:
            if t in asleep:
                stats["pruned"] += 1
                continue
            v = system.apply(u, t)
            stats["transitions"] += 1
            edges.setdefault((u, v), []).append(t)
            if v in graph:                # an older state: not an edge of a shortest path
                continue
            z = frozenset(b for b in (*asleep, *done) if b in enabled and indep(b, t))
            if v in new:
                new[v] = new[v] & z
            else:
                new[v] = z
                if graph.number_of_nodes() + len(new) > max_states:
                    return "states"
            done.append(t)
    return list(new), edges, new


__all__ = ["REDUCTIONS", "SOUND_FOR", "sleep_level", "require_independence"]
