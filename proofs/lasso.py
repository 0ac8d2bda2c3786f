"""Liveness by explicit search for fair lassos over the abstract state graph.

`check_liveness` explores the executive's states breadth-first, keyed by their abstraction
(model/abstraction.py), so a run that goes on forever closes a cycle.  For each claim of
properties/liveness.py and each wait key, it takes the subgraph of reachable abstract
states in which that wait goes on (and whose edges do not end it), splits it into strongly
connected components (networkx), and looks for one that admits a fair cycle: by weak
fairness this holds exactly when every agent (and time) enabled in all of its states has an
edge in it.  A violation is a concrete lasso: the BFS prefix to the component, then a cycle
through all its states and the edges fairness needs, replayed on the executive step by step,
and accepted only when its last state's abstraction equals the loop state's.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Hashable

import networkx as nx

from promisecheck.model.abstraction import abstract_state, abstract_step, concrete_step
from promisecheck.model.errors import PromisecheckError
from promisecheck.model.executive import apply_step, enabled_steps, initial_state, successors
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import State, Step
from promisecheck.proofs.verdict import (
    HOLDS_TO_DEPTH,
    UNKNOWN,
    VIOLATED,
    Counterexample,
    Progress,
    Verdict,
)
from promisecheck.properties.liveness import LIVENESS, LivenessClaim


@dataclass
class AbstractGraph:
    """Abstract states (nodes, with `rep`: a concrete state, `parent`/`via`: the BFS tree in
    concrete steps) and abstract edges labelled by abstract steps."""
    scn: Scenario
    graph: nx.MultiDiGraph
    init: State
    rep: dict[State, State] = field(default_factory=dict)
    parent: dict[State, tuple[State, Step] | None] = field(default_factory=dict)
    complete: bool = False
    reason: str = ""
    depth: int = 0
    expanded: set[State] = field(default_factory=set)

    def complete_node(self, u: State) -> bool:
        """u's successors are all in the graph (it was expanded, not cut off by a limit)."""
        return u in self.expanded


STUTTER = Step("stutter")
"""The pseudo-step of a state with no step at all (a deadlock): the run stays there forever."""


def explore_abstract(scn: Scenario, max_states: int = 20_000, budget: float | None = None,
                     max_depth: int | None = None) -> AbstractGraph:
    start = time.monotonic()
    s0 = initial_state(scn)
    a0 = abstract_state(scn, s0)
    g = AbstractGraph(scn, nx.MultiDiGraph(), a0)
    g.graph.add_node(a0)
    g.rep[a0], g.parent[a0] = s0, None
    front, depth = deque([a0]), 0
    while front:
        if max_depth is not None and depth >= max_depth:
            g.reason = f"explored to depth {depth}"
            return g
        nxt: deque[State] = deque()
        for u in front:
            if budget is not None and time.monotonic() - start > budget:
                g.reason = f"time budget of {budget:g} s ran out at depth {depth}"
                return g
            s = g.rep[u]
            for step, s2 in successors(scn, s):
                v = abstract_state(scn, s2)
                if v not in g.rep:
                    if len(g.rep) >= max_states:
                        g.reason = f"state limit of {max_states} abstract states reached"
                        return g
                    g.rep[v], g.parent[v] = s2, (u, step)
                    g.graph.add_node(v)
                    nxt.append(v)
                g.graph.add_edge(u, v, step=abstract_step(s, step))
            g.expanded.add(u)
        front, depth = nxt, depth + 1
        g.depth = depth
    g.complete, g.reason = True, f"all {len(g.rep)} reachable abstract states explored"
    return g


def _enabled_agents(scn: Scenario, s: State) -> tuple[frozenset[int], bool]:
    steps = enabled_steps(scn, s)
    agents = frozenset(st.agent for st in steps if st.agent is not None and st.name != "stall_agent")
    return agents, any(st.name == "advance_time" for st in steps)


def _fair(g: AbstractGraph, comp: set[State], edges: list[tuple[State, State, Step]]) -> str | None:
    """None when a cycle through all of `comp` is fair; else who is starved."""
    if not edges:
        return "no cycle"
    en = [_enabled_agents(g.scn, g.rep[u]) for u in comp]
    always = frozenset.intersection(*[a for a, _ in en])
    taken = {st.agent for _, _, st in edges if st.agent is not None and st.name != "stall_agent"}
    # (a stutter edge sits on a state where nothing is enabled: nobody is starved there)
    starved = sorted(always - taken)
    if starved:
        return f"{g.scn.agents[starved[0]]} is enabled throughout but never moves"
    if all(t for _, t in en) and not any(st.name == "advance_time" for _, _, st in edges):
        return "time could advance throughout but never does"
    return None


def find_lasso(g: AbstractGraph, claim: LivenessClaim) -> tuple[Hashable, set[State], list] | None:
    """A reachable fair component on which some wait of `claim` goes on, or None."""
    keys: dict[Hashable, set[State]] = {}
    for u in g.graph.nodes:
        for k in claim.waiting(g.scn, u):
            keys.setdefault(k, set()).add(u)
    for key, nodes in sorted(keys.items(), key=lambda kv: repr(kv[0])):
        sub = nx.MultiDiGraph()
        sub.add_nodes_from(nodes)
        for u, v, d in g.graph.edges(data=True):
            if u in nodes and v in nodes and not claim.ends(u, d["step"], v):
                sub.add_edge(u, v, step=d["step"])
        for u in nodes:   # a state with no step at all stutters forever: its wait never ends
            if g.complete_node(u) and g.graph.out_degree(u) == 0 and not u.ended:
                sub.add_edge(u, u, step=STUTTER)
        for comp in nx.strongly_connected_components(sub):
            edges = [(u, v, d["step"]) for u, v, d in sub.subgraph(comp).edges(data=True)]
            busy = not claim.busy or any(st.name in claim.busy for _, _, st in edges)
            if busy and _fair(g, comp, edges) is None:
                return key, comp, edges
    return None


def _path_to(g: AbstractGraph, node: State) -> list[Step]:
    steps: list[Step] = []
    while g.parent[node] is not None:
        node, st = g.parent[node]
        steps.append(st)
    return steps[::-1]


def _cycle(comp: set[State], edges: list[tuple[State, State, Step]], entry: State) -> list[Step]:
    """Abstract steps of a cycle from `entry` through every state and one edge per agent and
    for time (what fairness needs), back to `entry`."""
    h = nx.MultiDiGraph()
    for u, v, st in edges:
        h.add_edge(u, v, step=st)
    must = {}
    for u, v, st in edges:
        must.setdefault(st.agent if st.name != "advance_time" else "time", (u, v, st))
    targets = [("node", n) for n in comp if n != entry] + [("edge", e) for e in must.values()]
    out, at = [], entry
    for kind, x in targets:
        if kind == "node":
            out += _walk(h, at, x)
            at = x
        else:
            u, v, st = x
            out += _walk(h, at, u) + [st]
            at = v
    return out + _walk(h, at, entry)


def _walk(h: nx.MultiDiGraph, u: State, v: State) -> list[Step]:
    if u == v:
        return []
    path = nx.shortest_path(h, u, v)
    return [next(iter(h.get_edge_data(a, b).values()))["step"] for a, b in zip(path, path[1:])]


def lasso_trace(g: AbstractGraph, comp: set[State], edges: list) -> tuple[list[State], list[Step], int] | str:
    """The concrete lasso, replayed; or why it does not replay or close."""
    scn = g.scn
    entry = min(comp, key=lambda n: len(_path_to(g, n)))
    s = initial_state(scn)
    states, steps = [s], []
    try:
        for st in _path_to(g, entry):
            s = apply_step(scn, s, st)
            states.append(s)
            steps.append(st)
        loop = len(states) - 1
        for ast in _cycle(comp, edges, entry):
            if ast == STUTTER:
                continue
            st = concrete_step(s, ast)
            s = apply_step(scn, s, st)
            states.append(s)
            steps.append(st)
    except PromisecheckError as exc:
        return f"the lasso does not replay: {exc}"
    if abstract_state(scn, states[-1]) != abstract_state(scn, states[loop]):
        return "the lasso does not close: its last state differs from the loop state"
    return states, steps, loop


def check_liveness(scn: Scenario, properties: tuple[str, ...], *, max_states: int = 20_000,
                   budget: float | None = None, depth: int | None = None,
                   progress: Callable[[Progress], None] | None = None) -> dict[str, Verdict]:
    t0 = time.monotonic()
    g = explore_abstract(scn, max_states, budget, depth)
    out = {}
    for name in properties:
        claim = LIVENESS[name]
        found = find_lasso(g, claim)
        if found is None:
            status = HOLDS_TO_DEPTH if g.complete or depth is not None else UNKNOWN
            reach = g.depth if not g.complete else g.depth
            why = (f"no fair lasso: {g.reason} (explicit search over abstract time; not "
                   "certified)") if g.complete else f"no fair lasso found; {g.reason}"
            out[name] = Verdict(name, status, reach, why, seconds=time.monotonic() - t0)
            continue
        key, comp, edges = found
        trace = lasso_trace(g, comp, edges)
        if isinstance(trace, str):
            out[name] = Verdict(name, UNKNOWN, g.depth, f"lasso rejected: {trace}",
                                seconds=time.monotonic() - t0)
            continue
        states, steps, loop = trace
        msg = f"{claim.describe(scn, key)} (lasso: the last state returns to state {loop})"
        out[name] = Verdict(name, VIOLATED, len(steps), msg,
                            Counterexample(name, steps, states, msg, loop),
                            seconds=time.monotonic() - t0)
        if progress:
            progress(Progress(len(steps), time.monotonic() - t0, []))
    return out


__all__ = ["check_liveness", "explore_abstract", "find_lasso", "lasso_trace", "AbstractGraph"]


def lasso_violation(scn: Scenario, name: str, states: list[State], steps: list[Step],
                    loop: int) -> tuple[str | None, str | None]:
    """(the claim's message, why not) for a replayed lasso: it must close in abstract time,
    some wait of the claim must go on in every state of its cycle, no edge of the cycle may
    end it, and the cycle must be fair (a cycle of no steps: its state has none enabled)."""
    claim = LIVENESS.get(name)
    if claim is None:
        return None, f"a lasso must violate a liveness property, not {name}"
    if not 0 <= loop < len(states):
        return None, f"loop {loop} is not a state of the trace"
    if abstract_state(scn, states[-1]) != abstract_state(scn, states[loop]):
        return None, "the lasso does not close: its last state differs from the loop state"
    cyc, csteps = states[loop:], steps[loop:]
    if not csteps and (enabled_steps(scn, cyc[0]) or cyc[0].ended):
        return None, "a lasso without steps must end in a state where no step is enabled"
    waits = frozenset.intersection(*[claim.waiting(scn, abstract_state(scn, s)) for s in cyc])
    if not waits:
        return None, f"no wait of {name} goes on through the whole cycle"
    if any(claim.ends(abstract_state(scn, u), st, abstract_state(scn, v))
           for u, st, v in zip(cyc, csteps, cyc[1:])):
        return None, f"the cycle ends the wait ({name})"
    if claim.busy and not any(st.name in claim.busy for st in csteps):
        return None, "the cycle is idle: nobody formulates, retries or is rejected on it"
    g = AbstractGraph(scn, nx.MultiDiGraph(), abstract_state(scn, states[0]))
    g.rep = {abstract_state(scn, s): s for s in cyc}
    edges = [(abstract_state(scn, u), abstract_state(scn, v), abstract_step(u, st))
             for u, st, v in zip(cyc, csteps, cyc[1:])]
    unfair = _fair(g, set(g.rep), edges) if csteps else None
    if unfair:
        return None, f"the cycle is not fair: {unfair}"
    key = min(waits, key=repr)
    return f"{claim.describe(scn, key)} (lasso: the last state returns to state {loop})", None


__all__ += ["lasso_violation"]
