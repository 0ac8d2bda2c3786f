"""The explicit-state engine (proofs/explicit.py) and BMC (proofs/bmc.py) are two views of one
system: they reach the same states at every depth, give every property the same verdict at
the same depth, and find violations at the same minimal depth.  The default profile runs
small catalogue entries at small depths; `-m slow` runs the whole catalogue deeper.
"""
from __future__ import annotations

import time
from dataclasses import replace

import pytest
import z3

from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.model.state import Step
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.explicit import (
    DECIDED,
    EXHAUSTED,
    EXPLORED_TO_DEPTH,
    STATE_LIMIT,
    TIME_BUDGET,
    BfsProgress,
    StateLimitExceeded,
    bmc_reachable_counts,
    bmc_reachable_levels,
    certify_closed,
    check_explicit,
    check_explicit_system,
    explore,
    explore_system,
    first_violation,
    verdicts_of,
)
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.proofs.trace import replay
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, PROVED, UNKNOWN, VIOLATED
from promisecheck.properties.claims import PROPERTIES, check_run
from promisecheck.scenarios.catalogue import CATALOGUE, Mini, entry, mini_spec

COUNT_ENTRIES = ("scenario1", "scenario3", "bug-take-delayed-resource",
                 "bug-promises-at-formulation", "scenario4")
COUNT_DEPTH = 6
VERDICT_RUNS = (("scenario1", 8), ("scenario3", 8), ("bug-take-delayed-resource", 7),
                ("bug-promises-at-formulation", 4), ("bug-reject-to-formulated", 5),
                ("promise-late", 10))
"""Default-profile (entry, depth) pairs, BMC on each a few seconds here; the 7 of
bug-take-delayed-resource is its violation's depth, so a violation on the last level counts."""
SLOW_VERDICT_RUNS = tuple((e.name, e.depth) for e in CATALOGUE
                          if (e.name, e.depth) not in VERDICT_RUNS)
PLANTED = tuple(e.name for e in CATALOGUE if e.planted in PROPERTIES)   # safety bugs


LATENCY_RUNS = (("scenario3", 1, 10), ("mutual-rejection", 1, 8), ("promise-late", 2, 12))
"""(entry, Options.latency, depth): counts and verdicts of BFS and BMC with late answers."""


def _scn(name: str, latency: int = 0) -> Scenario:
    scn = entry(name).scenario()
    return scn.with_options(latency=latency) if latency else scn


# ============================================================================ (a) counts
def _assert_counts_agree(name: str, depth: int, latency: int = 0) -> None:
    scn = _scn(name, latency)
    got = explore(scn, depth)
    want = bmc_reachable_counts(scn, depth)
    assert got.counts == want, (name, got.counts, want)
    assert sum(got.frontier) == got.counts[-1], (got.frontier, got.counts)


@pytest.mark.parametrize("name", COUNT_ENTRIES)
def test_counts_per_depth_agree_with_bmc(name: str) -> None:
    _assert_counts_agree(name, COUNT_DEPTH)


DEEP_COUNT_DEPTH = {"xenonite-start-machine-waits": 6}
"""Entries counted to a smaller depth than 10: the cut-down Xenonite has 3,018 states to depth
10, which z3 enumerates in 650 s (337 to depth 6: 38 s)."""


@pytest.mark.slow
@pytest.mark.parametrize("name", [e.name for e in CATALOGUE])
def test_counts_per_depth_agree_with_bmc_deep(name: str) -> None:
    _assert_counts_agree(name, DEEP_COUNT_DEPTH.get(name, 10))


def _stuck0() -> Scenario:
    """Deadlocked in its initial state: nobody can formulate anything (test_bmc_exact_k.py)."""
    return compile_scenario(mini_spec("stuck0", Mini(starters=(), cleaners=())))


def _stuck_k() -> Scenario:
    """One robot starts the machine, nobody can clean it, the end condition never holds."""
    spec = mini_spec("stuck-k", Mini(robots=("WALL-E",), starters=("WALL-E",), cleaners=()))
    return compile_scenario(replace(spec, end_condition="(machine-in-state M1 IDLE)"))


@pytest.mark.parametrize("make", (_stuck0, _stuck_k), ids=("stuck0", "stuck-k"))
def test_counts_agree_on_systems_with_dead_ends(make) -> None:
    """A state without successors is counted at its depth: an unrolling of one transition
    too many (the pysmt tutorial's bug, STYLE.md) would lose it."""
    scn = make()
    got, want = explore(scn, 10).counts, bmc_reachable_counts(scn, 10)
    assert got == want, (got, want)


def test_states_after_exactly_k_steps_are_the_same_sets() -> None:
    """Not only the numbers: the very states after exactly k transitions coincide."""
    scn = _scn("bug-promises-at-formulation")
    exp = explore(scn, COUNT_DEPTH)
    for k, layer in enumerate(bmc_reachable_levels(scn, COUNT_DEPTH)):
        got = exp.reachable_in_exactly(k)
        assert got == layer, (k, len(got), len(layer))


def test_bmc_enumeration_respects_its_limit() -> None:
    with pytest.raises(StateLimitExceeded):
        bmc_reachable_counts(_scn("scenario4"), 3, max_states=2)


# ============================================================================ (b) verdicts
def _agree(bmc_status: str, bfs_status: str) -> bool:
    """Same status; or BFS proved what BMC could only bound (the space was exhausted)."""
    return bmc_status == bfs_status or (bmc_status == HOLDS_TO_DEPTH and bfs_status == PROVED)


def _assert_same_verdicts(name: str, depth: int, latency: int = 0) -> None:
    scn = _scn(name, latency)
    want = bmc(scn, PROPERTIES, depth)
    got = {v.property: v for v in check_explicit(scn, PROPERTIES, depth)}
    for p in PROPERTIES:
        b, x = want[p], got[p]
        assert _agree(b.status, x.status), (name, p, b.describe(), x.describe())
        if b.status != VIOLATED:
            continue
        lengths = (x.depth, b.depth, len(x.trace.steps), len(b.trace.steps))
        assert len(set(lengths)) == 1, (name, p, lengths)
        below = {v.property: v for v in check_explicit(scn, (p,), depth=x.depth - 1)}[p]
        assert below.status != VIOLATED, (name, p, below.describe())


@pytest.mark.parametrize(("name", "depth"), VERDICT_RUNS)
def test_same_verdicts_as_bmc(name: str, depth: int) -> None:
    _assert_same_verdicts(name, depth)


@pytest.mark.parametrize(("name", "latency", "depth"), LATENCY_RUNS)
def test_counts_and_verdicts_agree_with_bmc_with_latency(name: str, latency: int,
                                                         depth: int) -> None:
    _assert_counts_agree(name, COUNT_DEPTH, latency)
    _assert_same_verdicts(name, depth, latency)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "depth"), SLOW_VERDICT_RUNS)
def test_same_verdicts_as_bmc_whole_catalogue(name: str, depth: int) -> None:
    _assert_same_verdicts(name, depth)


def test_whole_catalogue_gets_its_expected_verdicts() -> None:
    """Every engine runs the whole catalogue (STYLE.md): BFS is cheap enough for all of it."""
    for e in CATALOGUE:
        for v in check_explicit(e.scenario(), PROPERTIES, e.depth):
            want = e.expected[v.property]
            ok = v.status == VIOLATED if want == "violated" else v.status in (HOLDS_TO_DEPTH, PROVED)
            assert ok, (e.name, v.property, want, v.describe())


# ============================================================================ (c) exactly k
def test_deadlock_at_depth_zero_is_found_at_depth_zero() -> None:
    scn = _stuck0()
    for depth in (0, 3):
        v = check_explicit(scn, ("deadlock_freedom",), depth)[0]
        assert v.status == VIOLATED and v.depth == 0, (depth, v.describe())
        assert v.trace.steps == [], v.trace.steps


def test_deadlock_after_k_steps_needs_exactly_depth_k() -> None:
    """The deadlock-after-k system of test_bmc_exact_k.py: BFS finds it at BMC's k, not before."""
    scn = _stuck_k()
    at0 = check_explicit(scn, ("deadlock_freedom",), 0)[0]
    assert at0.status == HOLDS_TO_DEPTH and at0.depth == 0, at0.describe()
    found = check_explicit(scn, ("deadlock_freedom",), 12)[0]
    assert found.status == VIOLATED, found.describe()
    k = found.depth
    assert k >= 1 and len(found.trace.steps) == k, (len(found.trace.steps), k)
    below = check_explicit(scn, ("deadlock_freedom",), k - 1)[0]
    assert below.status == HOLDS_TO_DEPTH and below.depth == k - 1, (k, below.describe())
    at1 = check_explicit(scn, ("deadlock_freedom",), 1)[0]
    assert at1.status == (VIOLATED if k == 1 else HOLDS_TO_DEPTH), (k, at1.describe())
    want = bmc(scn, ("deadlock_freedom",), 12)["deadlock_freedom"]
    assert want.depth == k, (want.describe(), k)


# ============================================================================ (d) planted bugs
@pytest.mark.parametrize("name", PLANTED)
def test_planted_bug_is_violated_under_bfs(name: str) -> None:
    e = entry(name)
    scn = e.scenario()
    v = check_explicit(scn, (e.planted,), e.depth)[0]
    assert v.status == VIOLATED, (name, v.describe())
    run = replay(scn, v.trace.steps)
    assert run.mismatch is None and run.states == v.trace.states, (name, run.mismatch)
    states, steps = v.trace.states, v.trace.steps
    assert check_run(scn, states, steps, (e.planted,))[e.planted] is not None, name
    assert check_run(scn, states[:-1], steps[:-1], (e.planted,))[e.planted] is None, name


# ============================================================================ engine honesty
def test_state_limit_gives_unknown_never_holds() -> None:
    scn = _scn("scenario3")
    exp = explore(scn, 10, max_states=5)
    assert exp.status == STATE_LIMIT and exp.reached < 10, (exp.status, exp.reached)
    assert exp.counts[-1] <= 5 < explore(scn, exp.reached + 1).counts[-1], exp.counts
    for v in check_explicit(scn, PROPERTIES, 10, max_states=5):
        assert v.status == UNKNOWN and v.depth == exp.reached, v.describe()
        assert "state limit" in v.reason, v.reason


def test_violation_before_the_state_limit_is_still_reported() -> None:
    scn = _scn("bug-promises-at-formulation")
    full = {v.property: v for v in check_explicit(scn, PROPERTIES, 8)}
    hit = full["promise_graph_acyclic"]
    limit = explore(scn, hit.depth).counts[-1]
    cut = {v.property: v for v in check_explicit(scn, PROPERTIES, 8, max_states=limit)}
    assert cut["promise_graph_acyclic"].status == VIOLATED, cut["promise_graph_acyclic"].describe()
    assert cut["promise_graph_acyclic"].depth == hit.depth, (cut["promise_graph_acyclic"].depth, hit.depth)
    others = [v for p, v in cut.items() if full[p].status != VIOLATED]
    assert others and all(v.status == UNKNOWN for v in others), [v.describe() for v in others]


def test_time_budget_gives_unknown() -> None:
    exp = explore(_scn("scenario4"), 10, budget=0.0)
    assert exp.status == TIME_BUDGET and exp.reached == 0, (exp.status, exp.reached)
    assert all(v.status == UNKNOWN for v in verdicts_of(exp)), exp.reason


@pytest.mark.parametrize("name", ["scenario2", "bug-take-delayed-resource", "bug-reject-to-formulated",
                                  "scenario4"])
def test_violations_found_during_the_search_are_the_ones_found_after_it(name: str) -> None:
    """explore(properties=…) evaluates the claims level by level as it goes; its first
    violations are first_violation's on the graph the search left, property by property."""
    scn = _scn(name)
    online = explore(scn, 12, properties=PROPERTIES)
    after = explore(scn, online.reached)
    for p in PROPERTIES:
        assert online.hits[p] == first_violation(after, p), (name, p, online.hits[p])
    assert any(online.hits.values()), name


def test_search_stops_once_every_property_it_checks_is_violated() -> None:
    e = entry("bug-promises-at-formulation")
    want = first_violation(explore(e.scenario(), 8), e.planted)
    exp = explore(e.scenario(), 30, properties=(e.planted,))
    assert exp.status == DECIDED and exp.reached == want.depth < 30, (exp.status, exp.reached)
    [v] = verdicts_of(exp, (e.planted,))
    assert v.status == VIOLATED and v.depth == want.depth, v.describe()
    [other] = verdicts_of(exp, ("resources_held_exclusively",))
    assert other.status == HOLDS_TO_DEPTH and other.depth == exp.reached, other.describe()


class _SlowClaims:
    """A ScenarioSystem whose claims take 5 ms each: the search's time goes to checking."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def __getattr__(self, attr):
        return getattr(self.inner, attr)

    def violation(self, *args):
        time.sleep(0.005)
        return self.inner.violation(*args)


def test_the_time_budget_covers_the_property_checks() -> None:
    """A budget that runs out while a level's claims are evaluated ends the search before that
    level: the graph holds only fully checked levels, and no property is said to hold."""
    system = _SlowClaims(ScenarioSystem(_scn("scenario4")))
    verdicts = check_explicit_system(system, PROPERTIES, 20, budget=1.0)
    exp = explore_system(system, 20, budget=1.0, properties=PROPERTIES)
    assert exp.status == TIME_BUDGET and "while checking depth" in exp.reason, exp.reason
    assert max(d for _, d in exp.graph.nodes(data="depth")) == exp.reached, exp.reached
    assert all(exp.graph.nodes[u]["depth"] < exp.reached for u, _ in exp.graph.edges), exp.reached
    assert all(v.status in (UNKNOWN, VIOLATED) for v in verdicts), [v.describe() for v in verdicts]


def test_progress_reports_every_depth() -> None:
    seen: list[BfsProgress] = []
    exp = explore(_scn("scenario4"), 6, progress=seen.append)
    assert exp.status == EXPLORED_TO_DEPTH, exp.status
    assert [p.depth for p in seen] == list(range(7)), [p.depth for p in seen]
    assert [p.states for p in seen] == exp.counts, ([p.states for p in seen], exp.counts)


def test_exhausted_state_space_is_proved_and_certified() -> None:
    scn = _scn("scenario1")
    exp = explore(scn, 40)
    assert exp.status == EXHAUSTED and exp.diameter is not None and exp.diameter < 40, exp.status
    assert exp.counts[exp.diameter:] == [exp.counts[-1]] * (41 - exp.diameter), exp.counts
    assert explore(scn, exp.diameter).status == EXPLORED_TO_DEPTH
    assert all(v.status == PROVED for v in verdicts_of(exp)), [v.describe() for v in verdicts_of(exp)]
    assert certify_closed(exp, PROPERTIES) == dict.fromkeys(PROPERTIES), "certificate refused"


def test_certificate_refuses_a_state_set_that_is_not_closed() -> None:
    exp = explore(_scn("scenario1"), 40)
    last = exp.level(exp.diameter)[0]
    exp.graph.remove_node(last)
    why = certify_closed(exp, ("deadlock_freedom",))["deadlock_freedom"]
    assert why is not None and "I ∧ T ⇒ I′" in why, why
    v = verdicts_of(exp, ("deadlock_freedom",))[0]
    assert v.status == HOLDS_TO_DEPTH and "not proved" in v.reason, v.describe()


def test_a_successor_missing_from_the_graph_is_found_by_z3s_model() -> None:
    """The graph only chooses the questions: with an edge taken out, z3's model of the
    closure question shows the missing successor, it is decoded (from the certificate's own
    z3 context) and found visited, and the set is still certified, with the edge back in
    the certificate's successor lists."""
    exp = explore(_scn("scenario1"), 40)
    nodes = list(exp.graph.nodes)
    u, v = next((a, b) for a, b in exp.graph.edges if a != b)
    exp.graph.remove_edge(u, v)
    assert certify_closed(exp, PROPERTIES) == dict.fromkeys(PROPERTIES), "certificate refused"
    assert nodes.index(v) in exp.certificate.nexts[nodes.index(u)], exp.certificate.nexts


def test_second_solver_refuses_a_state_set_that_is_not_closed() -> None:
    """Yices is asked the same conditions on its own (not only when z3 agreed)."""
    from promisecheck.proofs.explicit import _yices_part
    exp = explore(_scn("scenario1"), 40)
    system = exp.system
    trans = system.trans(0)

    def ask():
        nodes = list(exp.graph.nodes)
        index = {s: i for i, s in enumerate(nodes)}
        member = [system.state_is(0, s) for s in nodes]
        after = [system.state_is(1, s) for s in nodes]
        nexts = [[index[v] for v in exp.graph.successors(u)] for u in nodes]
        return _yices_part(member, after, nexts, trans, z3.BoolVal(False), z3.BoolVal(False))
    assert ask() is None
    exp.graph.remove_node(exp.level(exp.diameter)[0])
    why = ask()
    assert why is not None and "I ∧ T ⇒ I′" in why and "yices (sat)" in why, why


def test_certificate_refuses_a_state_set_without_the_initial_state() -> None:
    exp = explore(_scn("scenario1"), 40)
    exp.graph.remove_node(exp.init)
    why = certify_closed(exp, ("deadlock_freedom",))["deadlock_freedom"]
    assert why is not None and "init ⇒ I" in why, why


def test_certificate_refuses_a_violated_property() -> None:
    """Atomic locks: the planted entry's states are exhausted within depth 12 (with per-mutex
    locks the robots' mutual rejections go on to the horizon)."""
    spec = _scn("bug-reject-to-formulated").spec
    scn = compile_scenario(replace(spec, options=replace(spec.options, locks="atomic")))
    exp = explore(scn, 12)
    assert exp.status == EXHAUSTED, exp.status
    why = certify_closed(exp, ("lifecycle_legal",))["lifecycle_legal"]
    assert why is not None and "step claims" in why, why


def test_counterexample_that_does_not_replay_is_rejected() -> None:
    """Mislabel the first edge of the shortest path: replay must refuse the trace."""
    exp = explore(_scn("bug-take-delayed-resource"), 12)
    hit = first_violation(exp, "resources_held_exclusively")
    assert hit is not None and hit.depth >= 1, hit
    good = verdicts_of(exp, ("resources_held_exclusively",))[0]
    first, second = good.trace.states[0], good.trace.states[1]
    exp.graph.edges[first, second]["steps"] = (Step("finish_action", 0),)
    v = verdicts_of(exp, ("resources_held_exclusively",))[0]
    assert v.status == UNKNOWN and "counterexample rejected: step 0" in v.reason, v.describe()
