"""A second engine: explicit-state breadth-first search over the executive's successors.

What it guarantees.  `check_explicit(scn, properties, depth)` visits every state reachable in
at most `depth` steps (BFS from `initial_state` over `successors`, into a networkx graph) and
evaluates each property's concrete check (properties/claims.py) on every reached state and on
every labelled edge out of the states below the last level; depth k means exactly what it
means for BMC (proofs/bmc.py): states 0..k, transitions 0..k-1.  It returns the same `Verdict`
type and statuses as BMC: "violated" at the minimal depth, with a shortest-path counterexample
that is replayed on the executive (proofs/replay.py) before it is returned; "no
counterexample up to depth"; "unknown" with the reason (state limit or time budget: the
search is never silently truncated); and "proved" only when the search ran out of new states
before `depth` (the whole reachable state space was visited) *and* the z3 encoding
independently confirms the certificate: init ⇒ I, I ∧ T ⇒ I′ and I ⇒ P, where I is the
disjunction of the visited states.  When the encoding cannot confirm it (scenario not
encodable, too many states), the verdict stays "no counterexample up to depth".

The search runs on an `ExplicitSystem` (proofs/system.py): `explore_system` and
`check_explicit_system` take any system, `explore` and `check_explicit` a Scenario (through
`ScenarioSystem`).  An interrupt (Ctrl-C) ends the search like a limit does: the levels
visited so far count, every property without a violation there is unknown ("interrupted").

`bmc_reachable_counts` counts the same states on the encoding side (blocking-clause
enumeration of the state vector after exactly k transitions), so the two engines can be
compared state for state on tiny scenarios.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

import networkx as nx
import z3

from promisecheck.encodings.layout import (
    Unsupported,
    decode_state,
    encode_state,
    horizon_for_depth,
    model_values,
    state_equals,
)
from promisecheck.encodings.transition import Encoding
from promisecheck.model.errors import InputError, PromisecheckError
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import State, Step
from promisecheck.proofs.certificate import (
    Condition,
    Renaming,
    yices_check_condition,
    yices_check_goals,
)
from promisecheck.proofs.closed_set import (
    ClosedSetCertificate,
    Lazy,
    PartFailed,
    closed_set_conditions,
    describe_system,
    in_parts,
    member_solver,
    members_smt2,
    state_vars,
)
from promisecheck.proofs.por import REDUCTIONS, require_independence, sleep_level
from promisecheck.proofs.system import ExplicitSystem, ScenarioSystem, bad_or_false
from promisecheck.proofs.verdict import (
    HOLDS_TO_DEPTH,
    INTERRUPT_REASONS,
    INTERRUPTED,
    PROVED,
    UNKNOWN,
    VIOLATED,
    Verdict,
)
from promisecheck.properties.claims import PROPERTIES

EXPLORED_TO_DEPTH = "explored to depth"
"""Exploration status: every state within `depth` steps was visited, and there may be more."""
EXHAUSTED = "exhausted"
"""Exploration status: a level came out empty, so every reachable state was visited."""
DECIDED = "every property decided"
"""Exploration status: every property it was asked to check was violated by level `reached`,
so the search stopped there."""
TIME_BASES = ("absolute", "relative")
"""How the explicit search tells states apart: by their times, or by their times relative to
now (proofs/timeshift.py)."""
RELATIVE_DEPTH = 100_000
"""The depth the relative search is given by `check --time relative` and by auto: levels
until the shifted states close (the state limit and the budget stop it before)."""
STATE_LIMIT = "unknown: state limit"
TIME_BUDGET = "unknown: time budget"
STOPPED_BY_INTERRUPT = "unknown: interrupted"

DEFAULT_MAX_STATES = 200_000
CERTIFY_MAX_STATES = 2_000


class StateLimitExceeded(PromisecheckError):
    """An enumeration found more states than its limit allows (it says where)."""


@dataclass(frozen=True)
class BfsProgress:
    """One line per explored depth: the depth, states visited so far, seconds since start."""
    depth: int
    states: int
    seconds: float


@dataclass(frozen=True)
class CertifyProgress:
    """While a closed state set is certified (every CERTIFY_REPORT_S): states done of all,
    seconds since the certificate started."""
    done: int
    states: int
    seconds: float
    solver: str = "z3"


CERTIFY_REPORT_S = 5.0


@dataclass
class Exploration:
    """The result of `explore`.

    `graph` has one node per visited State (attribute `depth`: the BFS level where it was
    first reached) and an edge u → v for every state u below level `reached`, with the
    attribute `steps`: every labelled Step from u to v (several steps may join the same pair).
    `counts[k]` is the number of distinct states reachable in at most k steps and
    `frontier[k]` the number first reached at exactly k, for k = 0..reached.  `status` is
    EXPLORED_TO_DEPTH, EXHAUSTED (then `reached` = the requested depth and `diameter` is the
    last level with new states), STATE_LIMIT or TIME_BUDGET (then `reached` is the last
    level visited completely and `reason` says why).  `scn` is the Scenario when the system
    is a ScenarioSystem, else None.  `reduction` is "none" or "sleep" (proofs/por.py: the same
    states, fewer edges); `transitions` counts the steps applied, `pruned` the steps a sleep
    set skipped.  `hits`: for each property the search was asked to check as it went, the
    first violation in BFS order (None: none within the levels 0..reached)."""
    scn: Scenario | None
    init: State
    graph: nx.DiGraph
    depth: int
    reached: int
    status: str
    counts: list[int] = field(default_factory=list)
    frontier: list[int] = field(default_factory=list)
    diameter: int | None = None
    reason: str = ""
    seconds: float = 0.0
    system: ExplicitSystem | None = None
    reduction: str = "none"
    transitions: int = 0
    pruned: int = 0
    hits: dict[str, "Violation | None"] = field(default_factory=dict)
    certificate: Any = None
    """After `certify_closed` confirmed some property: the closed set as a stored certificate
    (proofs/closed_set.py), which the proved verdicts carry."""

    def level(self, k: int) -> list[State]:
        """The states first reached at depth k, in the order BFS found them."""
        return [s for s, d in self.graph.nodes(data="depth") if d == k]

    def reachable_in_exactly(self, k: int) -> set[State]:
        """States at the end of some path of exactly k steps (k ≤ reached)."""
        if k > self.reached:
            raise ValueError(f"only {self.reached} levels were explored, asked for {k}")
        layer = {self.init}
        for _ in range(k):
            layer = {v for u in layer for v in self.graph.successors(u)}
        return layer


# ============================================================================ exploration
def explore(scn: Scenario, depth: int, *, max_states: int = DEFAULT_MAX_STATES,
            budget: float | None = None, progress: Callable[[BfsProgress], None] | None = None,
            reduction: str = "none", properties: tuple[str, ...] = ()) -> Exploration:
    """`explore_system` on the scenario's executive."""
    return explore_system(ScenarioSystem(scn, horizon_for_depth(scn, depth)), depth,
                          max_states=max_states, budget=budget,
                          progress=progress, reduction=reduction, properties=properties)


def explore_system(system: ExplicitSystem, depth: int, *, max_states: int = DEFAULT_MAX_STATES,
                   budget: float | None = None,
                   progress: Callable[[BfsProgress], None] | None = None,
                   reduction: str = "none", properties: tuple[str, ...] = ()) -> Exploration:
    """Breadth-first search from the initial state, level by level, up to `depth` steps.

    A level is added to the graph only when it was built completely — and, for each of
    `properties` not yet violated, its step claims on the edges into the level and its state
    claims on the level's states were evaluated (`Exploration.hits`; the same first
    violations `first_violation` finds afterwards, so the time budget covers them): if it
    would take the graph past `max_states` states, the time budget runs out or the user
    interrupts, the search stops with the levels before it and says so in `status`.  Once
    every property has a violation, the search stops (status DECIDED)."""
    start = time.monotonic()
    if max_states < 1:
        raise InputError(f"max_states must be at least 1 (the initial state), got {max_states}",
                         source="explore")
    if reduction not in REDUCTIONS:
        raise InputError(f"unknown reduction {reduction!r}; expected one of {', '.join(REDUCTIONS)}",
                         source="explore")
    if reduction == "sleep":
        require_independence(system)
    init = system.initial()
    graph = nx.DiGraph()
    graph.add_node(init, depth=0)
    exp = Exploration(getattr(system, "scn", None), init, graph, depth, 0, EXPLORED_TO_DEPTH,
                      [1], [1], system=system, reduction=reduction,
                      hits=dict.fromkeys(properties))
    try:
        if _check_level(exp, 0, [], [init], budget, start) is not None:
            return _stopped(exp, TIME_BUDGET, f"time budget of {budget:.3g} s ran out while "
                            "checking depth 0", start)
        if exp.hits and all(exp.hits.values()):
            return _stopped(exp, DECIDED, "every property is violated at depth 0", start)
        return _levels(exp, max_states, budget, progress, start)
    except KeyboardInterrupt:
        return _stopped(exp, STOPPED_BY_INTERRUPT,
                        f"{INTERRUPTED} while building depth {exp.reached + 1}", start)


def _levels(exp: Exploration, max_states: int, budget: float | None,
            progress: Callable[[BfsProgress], None] | None, start: float) -> Exploration:
    """Add levels 1..depth to the graph until a level is empty or a limit stops the search."""
    graph, depth = exp.graph, exp.depth
    if progress:
        progress(BfsProgress(0, 1, time.monotonic() - start))
    front = [exp.init]
    sleep: dict[State, frozenset] = {}
    for k in range(1, depth + 1):
        if exp.reduction == "sleep":
            built = _sleep_level(exp, front, sleep, max_states, budget, start)
        else:
            built = _next_level(exp.system, graph, front, max_states, budget, start)
        if isinstance(built, _Stop):
            return _stopped(exp, built.status, f"{built.reason} while building depth {k}", start)
        new, edges = built
        _add_level(graph, new, edges, k)
        try:
            stop = _check_level(exp, k, front, new, budget, start)
        except KeyboardInterrupt:
            _remove_level(graph, front, new)
            raise
        if stop is not None:
            _remove_level(graph, front, new)
            return _stopped(exp, TIME_BUDGET, f"{stop} while checking depth {k}", start)
        exp.transitions += sum(len(st) for st in edges.values())
        exp.reached = k
        exp.frontier.append(len(new))
        exp.counts.append(graph.number_of_nodes())
        if progress:
            progress(BfsProgress(k, graph.number_of_nodes(), time.monotonic() - start))
        if not new:
            return _exhausted(exp, k, start)
        if exp.hits and all(exp.hits.values()):
            return _stopped(exp, DECIDED, f"every property is violated by depth {k}", start)
        front = new
    exp.seconds = time.monotonic() - start
    return exp


@dataclass(frozen=True)
class _Stop:
    """Why a level could not be built: STATE_LIMIT or TIME_BUDGET, and the limit's value."""
    status: str
    reason: str


def _next_level(system: ExplicitSystem, graph: nx.DiGraph, front: list[State], max_states: int,
                budget: float | None, start: float
                ) -> tuple[list[State], dict[tuple[State, State], list[Step]]] | _Stop:
    """The successors of `front` not yet in the graph, and every edge out of `front`; or
    which limit stopped it."""
    new: dict[State, None] = {}
    edges: dict[tuple[State, State], list[Step]] = {}
    for u in front:
        if budget is not None and time.monotonic() - start > budget:
            return _Stop(TIME_BUDGET, f"time budget of {budget:.3g} s ran out")
        for step, v in system.successors(u):
            edges.setdefault((u, v), []).append(step)
            if v not in graph and v not in new:
                new[v] = None
                if graph.number_of_nodes() + len(new) > max_states:
                    return _Stop(STATE_LIMIT, f"state limit of {max_states} states exceeded")
    return list(new), edges


def _sleep_level(exp: Exploration, front: list[State], sleep: dict[State, frozenset],
                 max_states: int, budget: float | None, start: float
                 ) -> tuple[list[State], dict[tuple[State, State], list[Step]]] | _Stop:
    """proofs/por.py's level with sleep sets; `sleep` becomes the new level's sleep sets."""
    stats = {"transitions": 0, "pruned": 0}
    built = sleep_level(exp.system, exp.graph, front, sleep, max_states, budget, start, stats)
    exp.pruned += stats["pruned"]
    if built == "time":
        return _Stop(TIME_BUDGET, f"time budget of {budget:.3g} s ran out")
    if built == "states":
        return _Stop(STATE_LIMIT, f"state limit of {max_states} states exceeded")
    new, edges, asleep = built
    sleep.clear()
    sleep.update(asleep)
    return new, edges


def _add_level(graph: nx.DiGraph, new: list[State],
               edges: dict[tuple[State, State], list[Step]], k: int) -> None:
    for v in new:
        graph.add_node(v, depth=k)
    for (u, v), steps in edges.items():
        graph.add_edge(u, v, steps=tuple(steps))


def _remove_level(graph: nx.DiGraph, front: list[State], new: list[State]) -> None:
    """Undo _add_level: the level's states and every edge out of the level before it."""
    for u in front:
        graph.remove_edges_from(list(graph.out_edges(u)))
    graph.remove_nodes_from(new)


def _check_level(exp: Exploration, k: int, front: list[State], new: list[State],
                 budget: float | None, start: float) -> str | None:
    """Record in exp.hits, for each property still without one, its first violation at depth
    k (_level_hit); the reason when the time budget ran out first, else None."""
    def late() -> bool:
        return budget is not None and time.monotonic() - start > budget
    for name in [n for n, hit in exp.hits.items() if hit is None]:
        hit = _level_hit(exp, name, k, front, new, late)
        if hit == _LATE:
            return f"time budget of {budget:.3g} s ran out"
        exp.hits[name] = hit
    return None


_LATE = "late"


def _level_hit(exp: Exploration, name: str, k: int, front: list[State], new: list[State],
               late: Callable[[], bool] = lambda: False) -> "Violation | None | str":
    """The first violation of `name` at depth k in BFS order: the step claims on the edges out
    of `front` (level k − 1), then the state claims on `new` (level k); _LATE when `late()`
    says the time is up before it is known."""
    for u in front:
        if late():
            return _LATE
        hit = _step_hit(exp, name, u, k)
        if hit:
            return hit
    for v in new:
        if late():
            return _LATE
        msg = exp.system.violation(name, "state", [v], [], 0)
        if msg:
            return Violation(k, msg, v)
    return None


def _stopped(exp: Exploration, status: str, reason: str, start: float) -> Exploration:
    exp.status, exp.reason, exp.seconds = status, reason, time.monotonic() - start
    return exp


def _exhausted(exp: Exploration, k: int, start: float) -> Exploration:
    """Level k is empty: no state is first reached at k or later, so the counts stay put."""
    exp.status, exp.diameter = EXHAUSTED, k - 1
    exp.frontier += [0] * (exp.depth - k)
    exp.counts += [exp.counts[-1]] * (exp.depth - k)
    exp.reached = exp.depth
    exp.reason = (f"all {exp.graph.number_of_nodes()} reachable states visited; "
                  f"none is new after depth {k - 1}")
    exp.seconds = time.monotonic() - start
    return exp


# ============================================================================ property checks
@dataclass(frozen=True)
class Violation:
    """A violation found on the graph: at `depth`, in `state` or on the edge (state, step, after)."""
    depth: int
    message: str
    state: State
    step: Step | None = None
    after: State | None = None


def check_explicit(scn: Scenario, properties: tuple[str, ...] = PROPERTIES, depth: int = 20, *,
                   max_states: int = DEFAULT_MAX_STATES, budget: float | None = None,
                   progress: Callable[[BfsProgress | CertifyProgress], None] | None = None,
                   certify_max_states: int = CERTIFY_MAX_STATES,
                   reduction: str = "none", time_base: str = "absolute",
                   workers: int = 1) -> list[Verdict]:
    """Check each property on every state and transition within `depth` steps (BMC's depth):
    one Verdict per property, in the order given.  `reduction="sleep"`: sleep sets
    (proofs/por.py), the same verdicts at the same depths from fewer transitions.

    `time_base="relative"`: search the states with their times relative to now
    (proofs/timeshift.py), which close where the concrete ones grow with the clock.  Its
    violations are rebuilt on the executive and replayed, its proofs certified over every
    state up to the encoding's horizon; what it leaves between (no violation within `depth`
    levels, or a closed set the certificate refuses) rests on the abstraction alone, so it
    is "unknown", never "no counterexample up to depth".  `workers`: processes that certify
    a closed set (`certify_closed`)."""
    if time_base not in TIME_BASES:
        raise InputError(f"unknown time base {time_base!r}; expected one of "
                         f"{', '.join(TIME_BASES)}", source="check_explicit")
    if time_base == "relative":
        from promisecheck.proofs.timeshift import RelativeTimeSystem
        return check_explicit_system(RelativeTimeSystem(scn), properties, depth,
                                     max_states=max_states, budget=budget, progress=progress,
                                     certify_max_states=certify_max_states, reduction=reduction,
                                     workers=workers)
    return check_explicit_system(ScenarioSystem(scn, horizon_for_depth(scn, depth)), properties,
                                 depth, max_states=max_states,
                                 budget=budget, progress=progress,
                                 certify_max_states=certify_max_states, reduction=reduction,
                                 workers=workers)


def check_explicit_system(system: ExplicitSystem, properties: tuple[str, ...], depth: int = 20,
                          *, max_states: int = DEFAULT_MAX_STATES, budget: float | None = None,
                          progress: Callable[[BfsProgress | CertifyProgress], None] | None = None,
                          certify_max_states: int = CERTIFY_MAX_STATES,
                          reduction: str = "none", workers: int = 1) -> list[Verdict]:
    """`check_explicit` on any explicit system; "proved" needs a system that is symbolic too
    (proofs/system.py), otherwise a search that exhausts the states ends as "no counterexample
    up to depth"."""
    exp = explore_system(system, depth, max_states=max_states, budget=budget, progress=progress,
                         reduction=reduction, properties=properties)
    try:
        return verdicts_of(exp, properties, certify_max_states, progress, workers)
    except KeyboardInterrupt:
        return [Verdict(name, UNKNOWN, exp.reached, INTERRUPTED, seconds=exp.seconds)
                for name in properties]


def verdicts_of(exp: Exploration, properties: tuple[str, ...] = PROPERTIES,
                certify_max_states: int = CERTIFY_MAX_STATES,
                progress: Callable[[CertifyProgress], None] | None = None,
                workers: int = 1) -> list[Verdict]:
    """The verdicts an exploration supports: violated (minimal depth, replayed trace), proved
    (exhausted and certified), no counterexample up to its depth, or unknown (it stopped early)."""
    hits = {name: exp.hits[name] if name in exp.hits else first_violation(exp, name)
            for name in properties}
    held = tuple(name for name, hit in hits.items() if hit is None)
    try:
        certified = (certify_closed(exp, held, certify_max_states, progress, workers)
                     if exp.status == EXHAUSTED and held else {})
    except KeyboardInterrupt:
        exp.status, exp.reason = STOPPED_BY_INTERRUPT, f"{INTERRUPTED} while certifying"
        certified = {}
    return [_violated(exp, name, hits[name]) if hits[name] is not None
            else _not_violated(exp, name, certified.get(name, "")) for name in properties]


def first_violation(exp: Exploration, name: str) -> Violation | None:
    """The first violation of property `name` in BFS order, hence at the minimal depth: at
    each depth k the step claims on edges into level k, then the state claims on level k."""
    by_level: dict[int, list[State]] = {}
    for s, d in exp.graph.nodes(data="depth"):
        by_level.setdefault(d, []).append(s)
    for k in range(exp.reached + 1):
        hit = _level_hit(exp, name, k, by_level.get(k - 1, []) if k > 0 else [],
                         by_level.get(k, []))
        if hit:
            return hit
    return None


def _step_hit(exp: Exploration, name: str, u: State, k: int) -> Violation | None:
    for v, data in exp.graph.adj[u].items():
        for step in data["steps"]:
            msg = exp.system.violation(name, "step", [u, v], [step], 0)
            if msg:
                return Violation(k, msg, u, step, v)
    return None


def _violated(exp: Exploration, name: str, hit: Violation) -> Verdict:
    """The shortest path to the violation, replayed on the executive and checked again."""
    path = nx.shortest_path(exp.graph, exp.init, hit.state)
    steps = [exp.graph.edges[u, v]["steps"][0] for u, v in zip(path, path[1:])]
    if hit.step is not None:
        steps.append(hit.step)
    want = path + ([hit.after] if hit.after is not None else [])
    found = exp.system.confirm(name, "step" if hit.step is not None else "state", steps, want)
    if isinstance(found, str) or len(steps) != hit.depth:
        why = found if isinstance(found, str) else (
            f"trace of {len(steps)} steps for a violation at depth {hit.depth}")
        return Verdict(name, UNKNOWN, max(0, hit.depth - 1), f"counterexample rejected: {why}",
                       seconds=exp.seconds)
    return Verdict(name, VIOLATED, hit.depth, found.message, found, seconds=exp.seconds)


def _not_violated(exp: Exploration, name: str, failed: str | None) -> Verdict:
    """No violation within the explored levels; "proved" only with a certificate (failed is
    None).  On an abstraction (a system with `abstraction`, proofs/timeshift.py) the search's
    own "none within depth k" is not a bounded verdict about the executive: unknown."""
    if exp.status in (STATE_LIMIT, TIME_BUDGET, STOPPED_BY_INTERRUPT):
        return Verdict(name, UNKNOWN, exp.reached, exp.reason, seconds=exp.seconds)
    if exp.status == EXHAUSTED and failed is None:
        return Verdict(name, PROVED, exp.depth,
                       f"{exp.reason}; closure and property confirmed on the encoding by z3 "
                       "and yices"
                       + getattr(exp.system, "proof_scope", ""), seconds=exp.seconds,
                       certificate=exp.certificate)
    why = f"{exp.reason}, but not proved: {failed}" if exp.status == EXHAUSTED else ""
    abstraction = getattr(exp.system, "abstraction", None)
    if abstraction:
        searched = exp.diameter if exp.status == EXHAUSTED else exp.reached
        return Verdict(name, UNKNOWN, searched, f"{abstraction}: "
                       + (why or f"no violation within {searched} levels")
                       + "; not certified, so not a bounded verdict either", seconds=exp.seconds)
    return Verdict(name, HOLDS_TO_DEPTH, exp.depth if exp.status == EXHAUSTED else exp.reached,
                   why, seconds=exp.seconds)


# ============================================================================ certificate
def certify_closed(exp: Exploration, names: tuple[str, ...],
                   max_states: int = CERTIFY_MAX_STATES,
                   progress: Callable[[CertifyProgress], None] | None = None,
                   workers: int = 1) -> dict[str, str | None]:
    """Re-check "proved" on the z3 encoding, independently of the executive.  With
    I(v) = ∨ over the visited states s of (v = s) (`system.state_is`), the certificate is that
    init ∧ ¬I(0) and I(0) ∧ T(0) ∧ ¬I(1) are unsat (I holds initially and is closed under the
    transition relation), and, per property, I(0) ∧ bad_state(0) and I(0) ∧ T(0) ∧ bad_step(0)
    are unsat.  Per property: None when all its queries are unsat, otherwise why not.

    Each is asked one visited state u at a time (the disjunction of these is the condition),
    and the closure as (u = s) ∧ T(0) ∧ ¬S(1), where S is a set of visited states — u's
    successors in the graph to start with.  That implies the query with ¬I(1).  Where z3 finds
    a model, its next state is decoded; if it is a visited state too, it joins S and z3 is
    asked again, else the set is not closed.  The graph only chooses the questions; every
    answer is z3's, then Yices 2's (`_yices_part`).  `workers` > 1: the states are split into
    that many parts, each asked of both solvers in its own process (proofs/closed_set.py
    `in_parts`)."""
    n = exp.graph.number_of_nodes()
    if n > max_states:
        return dict.fromkeys(names, f"{n} states are too many to certify (limit {max_states})")
    system = exp.system
    if not hasattr(system, "state_is"):
        return dict.fromkeys(names, "the system has no symbolic side to certify it")
    nodes = list(exp.graph.nodes)
    index = {s: i for i, s in enumerate(nodes)}
    try:
        init, trans = system.init(), system.trans(0)
        member = Lazy(lambda i: system.state_is(0, nodes[i]))
        after = _renamed(system, member, nodes)
        init_member = index.get(exp.init)
        start_is = member[init_member] if init_member is not None else z3.BoolVal(False)
    except Unsupported as exc:
        return dict.fromkeys(names, f"the encoding does not cover this scenario ({exc})")
    if _refuted("", _solver(init), z3.Not(start_is)):
        start_is, init_member = z3.Or([member[i] for i in range(n)]), None
        closed = _refuted("init ⇒ I", _solver(init), z3.Not(start_is))
        if closed:
            return dict.fromkeys(names, closed)
    first = yices_check_condition(Condition("init ⇒ I", (init,), (start_is,)), None)
    if first != "unsat":
        return dict.fromkeys(names, f"init ⇒ I is not confirmed by the second solver, yices "
                                    f"({first})")
    bad_states = {name: bad_or_false(system, name, "state", 0) for name in names}
    bad_steps = {name: bad_or_false(system, name, "step", 0) for name in names}
    start = time.monotonic()

    def part(lo: int, hi: int, report) -> dict:
        return _certify_part(exp, nodes, index, member, after, lo, hi, trans, names,
                             bad_states, bad_steps, report)

    def reporting(done: int, solver: str) -> None:
        if progress:
            progress(CertifyProgress(done, n, time.monotonic() - start, solver))
    try:
        parts = in_parts(n, workers, part, reporting)
    except PartFailed as exc:
        return dict.fromkeys(names, f"not certified: {exc}")
    except Unsupported as exc:
        return dict.fromkeys(names, f"the encoding does not cover this scenario ({exc})")
    out: dict[str, str | None] = dict.fromkeys(names)
    for got in parts:
        if got["closure"] is not None:
            return dict.fromkeys(names, got["closure"])
        for name, why in got["failed"].items():
            if out[name] is None:
                out[name] = why
    held = [name for name in names if out[name] is None]
    if held:
        exp.certificate = _stored(exp, [t for got in parts for t in got["texts"]],
                                  [nx for got in parts for nx in got["nexts"]], tuple(held),
                                  init_member)
    return out


def _renamed(system: Any, member: Lazy, nodes: list) -> Lazy:
    """The members over state 1: renamed from state 0 where the system lists its variables
    (a prepared substitution, far cheaper than building the predicate again), else built."""
    symbolic = getattr(system, "symbolic", system)
    if not hasattr(symbolic, "vars_of"):
        return Lazy(lambda i: system.state_is(1, nodes[i]))
    rename = Renaming(symbolic, 0, 1)
    return Lazy(lambda i: rename(member[i]))


def _certify_part(exp: Exploration, nodes: list, index: dict, member: Lazy, after: Lazy,
                  lo: int, hi: int, trans: z3.BoolRef, names: tuple[str, ...],
                  bad_states: dict, bad_steps: dict, report) -> dict:
    """`certify_closed`'s questions for the visited states lo..hi-1: z3's, then Yices 2's.
    What comes back (from another process, when there are parts) is plain data: "closure"
    (why the set is not closed from one of these states, or None), "failed" (property → why
    a claim is not confirmed), "nexts" (per state, the indices of its confirmed successors)
    and "texts" (the members as SMT-LIB2)."""
    system = exp.system
    own = OwnContext()
    failed: dict[str, str] = {}
    nexts: list[list[int]] = []
    last = time.monotonic()
    for i in range(lo, hi):
        if report and time.monotonic() - last > CERTIFY_REPORT_S:
            last = time.monotonic()
            report(i - lo, "z3")
        u, here = nodes[i], member[i]
        found = _closed_from(system, exp.graph, u, here, trans, after, index, own)
        if isinstance(found, str):
            return {"closure": f"I ∧ T ⇒ I′ is not confirmed by z3 ({found}), from a state at "
                               f"depth {exp.graph.nodes[u].get('depth')}"}
        nexts.append(found)
        mine = own.moved(here)
        for label, bads, context in (("I ⇒ P (state claims)", bad_states, (mine,)),
                                     ("I ∧ T ⇒ P (step claims)", bad_steps,
                                      (mine, own.kept(trans)))):
            open_ = [name for name in names if name not in failed and not z3.is_false(bads[name])]
            if open_ and _refuted("", own.solver(*context),
                                  z3.Or([own.kept(bads[n]) for n in open_])):
                for name in open_:
                    why = _refuted(label, own.solver(*context), own.kept(bads[name]))
                    if why:
                        failed[name] = why
    if report:
        report(0, "yices")
    held = [name for name in names if name not in failed]
    if held:
        second = _yices_part([member[i] for i in range(lo, hi)], after, nexts, trans,
                             z3.Or([bad_states[n] for n in held]),
                             z3.Or([bad_steps[n] for n in held]), state_vars(system),
                             report and (lambda done: report(done, "yices")))
        if second:
            failed.update(dict.fromkeys(held, second))
    return {"closure": None, "failed": failed, "nexts": nexts,
            "texts": [members_smt2([member[i] for i in range(lo, hi)])]}


def _stored(exp: Exploration, texts: list[str], nexts: list[list[int]], held: tuple[str, ...],
            init: int | None) -> ClosedSetCertificate | None:
    """The confirmed closed set as a certificate a file can hold (proofs/closed_set.py);
    None for a system not built from a scenario (nothing could rebuild it from a file)."""
    desc = describe_system(getattr(exp.system, "symbolic", exp.system))
    if desc is None:
        return None
    engine = "bfs-relative" if getattr(exp.system, "abstraction", None) else "bfs"
    return ClosedSetCertificate.of(held, engine, texts, nexts, init, desc,
                                   {"z3": "unsat", "yices": "unsat"})


EXTRA_SUCCESSORS = 50
"""How many visited states beyond its graph successors z3's models may add to one state's
closure query before the certificate gives up."""


def _closed_from(system, graph: nx.DiGraph, u, here: z3.BoolRef, trans: z3.BoolRef,
                 after: Lazy, index: dict, own: "OwnContext") -> list[int] | str:
    """The visited states T leads to from the class of u, as z3 confirms (their indices):
    u's graph successors, plus those z3's models show (each decoded and found visited); or
    why not.  z3 is asked in the context `own` (the terms are translated into it)."""
    allowed = [index[v] for v in graph.successors(u)]
    decode = getattr(system, "visited_state", None)
    for _ in range(EXTRA_SUCCESSORS + 1):
        others = z3.Not(z3.Or([after[v] for v in allowed])) if allowed else z3.BoolVal(True)
        solver = own.solver(own.moved(here), own.kept(trans), own.moved(others))
        res = solver.check()
        if res == z3.unsat:
            return allowed
        if res == z3.unknown:
            if solver.reason_unknown() in INTERRUPT_REASONS:
                raise KeyboardInterrupt
            return f"unknown: {solver.reason_unknown()}"
        nxt = decode(own.model(solver.model()), 1) if decode else None
        if nxt is None or nxt not in index or index[nxt] in allowed:
            return "sat: a next state outside the visited set"
        allowed.append(index[nxt])
    return f"sat: more than {EXTRA_SUCCESSORS} next states beyond the graph's"


def _yices_part(members: list[z3.BoolRef], after: Lazy, nexts: list[list[int]],
                trans: z3.BoolRef, bad_state: z3.BoolRef, bad_step: z3.BoolRef,
                over: tuple[z3.ExprRef, ...] = (),
                report: Callable[[int], None] | None = None) -> str | None:
    """The same questions, asked of the second solver (Yices 2, proofs/certificate.py) as
    the verification conditions of proofs/closed_set.py with one goal per visited state u —
    u ⇒ one of the states z3 confirmed next, u ⇒ no bad state, u ∧ T ⇒ no bad step — each
    condition in one incremental run.  None when Yices answers unsat throughout."""
    for cond in closed_set_conditions(members, after, nexts, trans, bad_state, bad_step, over):
        answer = yices_check_goals(cond, None, report)
        if answer != "unsat":
            return f"{cond.label} is not confirmed by the second solver, yices ({answer})"
    return None


class OwnContext:
    """A z3 context of the certificate's own, for the questions asked per visited state.

    z3 answers the same question several times slower in a context where other large terms
    live (`python benchmarks/context_bloat.py`, two runs: the closure questions of
    bug-lock-kept-on-failure took 5.8–5.9 s in a fresh process and 16.3–18.3 s once three
    Xenonite encodings had been built beside them; in a context of their own 5.1–5.8 and
    5.5–6.1 s).  So each question's terms are translated into this context: those shared by
    every question (T, the claims) once (`kept`), a state's own predicates each time
    (`moved`).  Translation copies a term exactly; the answers are z3's as before."""

    def __init__(self) -> None:
        self.ctx = z3.Context()
        self._kept: dict[int, tuple[z3.ExprRef, z3.ExprRef]] = {}

    def kept(self, term: z3.ExprRef) -> z3.ExprRef:
        """`term` in this context, translated once and kept for the next question."""
        got = self._kept.get(term.get_id())
        if got is None or got[0] is not term:
            got = self._kept[term.get_id()] = (term, term.translate(self.ctx))
        return got[1]

    def moved(self, term: z3.ExprRef) -> z3.ExprRef:
        """`term` in this context, not kept (a term of one question)."""
        return term if term.ctx is self.ctx else term.translate(self.ctx)

    def solver(self, *assertions: z3.BoolRef) -> z3.Solver:
        """`_solver` in this context; the assertions must be in it already."""
        solver = member_solver(self.ctx)
        solver.add(*assertions)
        return solver

    def model(self, model: z3.ModelRef) -> "_Translated":
        """A model of this context that evaluates the main context's terms."""
        return _Translated(self, model)


class _Translated:
    """What the decoders ask of a model (`eval`), for terms of the main context."""

    def __init__(self, own: OwnContext, model: z3.ModelRef) -> None:
        self.own, self.inner = own, model

    def eval(self, term: z3.ExprRef, model_completion: bool = False) -> z3.ExprRef:
        value = self.inner.eval(self.own.kept(term), model_completion=model_completion)
        return value.translate(term.ctx)


def _solver(*assertions: z3.BoolRef) -> z3.Solver:
    """A fresh solver per question (z3 preprocesses a near-constant state far better than an
    incremental solver does; measured 4 × on bug-lock-kept-on-failure), set up for one
    member's questions (proofs/closed_set.py `member_solver`)."""
    solver = member_solver()
    solver.add(*assertions)
    return solver


def _refuted(label: str, solver: z3.Solver, query: z3.BoolRef) -> str | None:
    """None when `query` is unsat next to the solver's assertions, else what z3 said."""
    with solver:
        solver.add(query)
        res = solver.check()
        if res == z3.unsat:
            return None
        if res == z3.unknown and solver.reason_unknown() in INTERRUPT_REASONS:
            raise KeyboardInterrupt      # z3 took the Ctrl-C: its answer is not used
        why = f": {solver.reason_unknown()}" if res == z3.unknown else ""
    return f"{label} is not confirmed by z3 ({res}{why})"


# ============================================================================ BMC-side counts
def bmc_reachable_levels(scn: Scenario, depth: int, *, max_states: int = 5_000) -> list[set[State]]:
    """For k = 0..depth, the distinct states at the end of some path of exactly k transitions
    of the z3 encoding: all values of sv(k) under init ∧ T(0) ∧ … ∧ T(k-1), enumerated with a
    blocking clause ¬(sv(k) = value) per value found.  Raises StateLimitExceeded when one
    depth has more than `max_states` values (this is for tiny scenarios)."""
    enc = Encoding.for_depth(scn, depth)
    solver = z3.SolverFor("QF_BV")   # incremental QF_BV: 3x faster than z3.Solver() here
    solver.add(enc.init(enc.sv(0)))
    out: list[set[State]] = []
    for k in range(depth + 1):
        if k > 0:
            solver.add(enc.transition(k - 1))
        out.append(set(_enumerate_states(enc, solver, k, max_states)))
    return out


def _enumerate_states(enc: Encoding, solver: z3.Solver, k: int, max_states: int) -> Iterator[State]:
    """Every value of sv(k); the blocking clauses are guarded by a literal of depth k, so
    they bind only this depth's queries and the solver keeps what it learnt."""
    level = z3.Bool(f"enumerate@{k}")
    found = 0
    while True:
        res = solver.check(level)
        if res == z3.unknown:
            raise PromisecheckError(f"z3 returned unknown at depth {k}: {solver.reason_unknown()}")
        if res == z3.unsat:
            return
        found += 1
        if found > max_states:
            raise StateLimitExceeded(f"more than {max_states} states after exactly {k} transitions")
        vals = model_values(enc.sv(k), solver.model())
        s = decode_state(enc.lay, vals)
        if encode_state(enc.lay, s) != vals:
            raise PromisecheckError(f"the encoding reaches a value of the state vector after {k} "
                                    "transitions that encodes no executive state")
        yield s
        solver.add(z3.Implies(level, z3.Not(state_equals(enc.sv(k), vals))))


def bmc_reachable_counts(scn: Scenario, depth: int, *, max_states: int = 5_000) -> list[int]:
    """counts[k]: distinct states of the encoding reachable in at most k transitions."""
    seen: set[State] = set()
    counts = []
    for layer in bmc_reachable_levels(scn, depth, max_states=max_states):
        seen |= layer
        counts.append(len(seen))
    return counts


__all__ = ["explore", "explore_system", "check_explicit", "check_explicit_system", "verdicts_of",
           "Violation", "first_violation", "certify_closed", "bmc_reachable_levels",
           "bmc_reachable_counts", "Exploration", "BfsProgress", "StateLimitExceeded",
           "EXPLORED_TO_DEPTH", "EXHAUSTED", "STATE_LIMIT", "TIME_BUDGET", "STOPPED_BY_INTERRUPT"]
