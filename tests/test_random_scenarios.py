"""The executive and the encoding are the same system, on random scenarios (testing/strategies.py).

One-step agreement: at a reachable state the executive's labelled successors equal those z3
enumerates from the transition relation.  Trace inclusion: every simulated run is a path of
the encoding.  BMC against the executive: every property gets the violation depth that an
exhaustive search of the executive's successors finds (or none), every counterexample replays
on the executive and its concrete check confirms it, and a violation a simulation meets within
the depth is one BMC reports.  The default profile uses scenarios of up to three goal classes;
`-m slow` runs the full sizes, more examples and deeper.
"""
from __future__ import annotations

from collections import Counter
from typing import Iterator

import pytest
import z3
from hypothesis import HealthCheck, Phase, find, given, note, settings
from hypothesis import strategies as st

from promisecheck.encodings.layout import encode_state, state_equals
from promisecheck.encodings.transition import Encoding
from promisecheck.model import scenario as sc
from promisecheck.model.executive import apply_step, initial_state, successors
from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.model.simulate import Run, simulate
from promisecheck.model.state import State, Step
from promisecheck.model.steps import STEP_NAMES
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.trace import replay
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, VIOLATED
from promisecheck.properties.claims import CLAIMS, PROPERTIES, check_run, claims_of
from promisecheck.testing.agree import z3_successors
from promisecheck.testing.strategies import Reached, describe_spec, reachable_states, scenarios

SMALL = dict(max_goal_classes=3)
"""Default-profile scenario sizes: up to 3 agents, 4 resources, 3 goal classes."""


def mixed(**sizes: object) -> st.SearchStrategy[Scenario]:
    """Plain random scenarios and ones built for the promise handover (acquire_delayed)."""
    return st.one_of(scenarios(**sizes), scenarios(handover=True, **sizes))


def examples(n: int) -> settings:
    """n examples, no deadline (z3 calls vary in time), no health check on slow data."""
    return settings(max_examples=n, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


COUNTS: Counter[str] = Counter()


@pytest.fixture(scope="module", autouse=True)
def _report_counts() -> Iterator[None]:
    """Print how many scenarios, states and steps this module checked (visible with -s)."""
    yield
    print(f"\n{__name__}: " + ", ".join(f"{k}={v}" for k, v in sorted(COUNTS.items())))


def _one_step_agreement(reached: Reached) -> None:
    """Every state of the walk, the last one included: z3's successors are the executive's."""
    scn, _, path = reached
    enc = Encoding(scn)
    COUNTS["agreement scenarios"] += 1
    for i, s in enumerate([initial_state(scn)] + [s for _, s in path]):
        _agree_at(enc, s, f"state {i} of the walk")


def _agree_at(enc: Encoding, s: State, where: str) -> None:
    got = z3_successors(enc, s)
    want = set(successors(enc.scn, s))
    COUNTS["agreement states"] += 1
    COUNTS["agreement successors"] += len(want)
    COUNTS.update(f"kind {st.name}" for st, _ in want)
    diff = sorted(st.label(enc.scn.agents) for st, _ in got ^ want)
    assert got == want, (f"{where}, t={s.now}", diff)


@examples(30)
@given(reachable_states(mixed(**SMALL), max_steps=16))
def test_one_step_agreement(reached: Reached) -> None:
    _one_step_agreement(reached)


@pytest.mark.slow
@examples(300)
@given(reachable_states(mixed(), max_steps=30))
def test_one_step_agreement_full_size(reached: Reached) -> None:
    _one_step_agreement(reached)


def _enabling(reached: Reached, kind: str) -> State | None:
    """The first state of the walk in which a step of `kind` is enabled."""
    scn = reached.scn
    for s in [initial_state(scn)] + [s for _, s in reached.path]:
        if any(st.name == kind for st, _ in successors(scn, s)):
            return s
    return None


@pytest.mark.parametrize("kind", STEP_NAMES)
def test_one_step_agreement_where_each_kind_is_enabled(kind: str) -> None:
    """Random walks are unlikely to reach every step kind (acquire_delayed needs a promise,
    a handover and a release), so search for a state enabling `kind` and compare there.
    The search is derandomized so that finding one is reproducible, not luck."""
    search = settings(phases=[Phase.generate], max_examples=5000, database=None,
                      derandomize=True, deadline=None, suppress_health_check=list(HealthCheck))
    reached = find(reachable_states(mixed(**SMALL), max_steps=30),
                   lambda r: _enabling(r, kind) is not None, settings=search)
    where = f"a state enabling {kind} of\n{describe_spec(reached.scn.spec)}\n"
    _agree_at(Encoding(reached.scn), _enabling(reached, kind), where)


# ============================================================================ trace inclusion
def _first_foreign_step(enc: Encoding, run: Run) -> str | None:
    """The first transition of the run that the encoding does not allow, named."""
    for i, (st, s, s2) in enumerate(zip(run.steps, run.states, run.states[1:])):
        solver = z3.Solver()
        solver.add(state_equals(enc.sv(0), encode_state(enc.lay, s)), enc.transition(0),
                   enc.step_equals(0, st), state_equals(enc.sv(1), encode_state(enc.lay, s2)))
        if solver.check() != z3.sat:
            return f"step {i} {st.label(enc.scn.agents)} at t={s.now}"
    return None


def _run_is_a_path(scn: Scenario, seed: int, length: int) -> None:
    enc = Encoding(scn)
    run = simulate(scn, seed, max_steps=length, scheduler="random")
    note(f"run: {run.status}, " + ", ".join(st.label(scn.agents) for st in run.steps))
    solver = z3.Solver()
    solver.add(enc.init(enc.sv(0)))
    for i, (st, s2) in enumerate(zip(run.steps, run.states[1:])):
        solver.add(enc.transition(i), enc.step_equals(i, st),
                   state_equals(enc.sv(i + 1), encode_state(enc.lay, s2)))
    COUNTS["inclusion runs"] += 1
    COUNTS["inclusion steps"] += len(run.steps)
    got = solver.check()
    assert got == z3.sat, (got, len(run.steps), _first_foreign_step(enc, run))


@examples(15)
@given(scn=mixed(**SMALL), seed=st.integers(0, 10_000))
def test_simulated_runs_are_paths_of_the_encoding(scn: Scenario, seed: int) -> None:
    _run_is_a_path(scn, seed, 20)


@pytest.mark.slow
@examples(100)
@given(scn=mixed(), seed=st.integers(0, 10_000))
def test_simulated_runs_are_paths_of_the_encoding_full_size(scn: Scenario, seed: int) -> None:
    _run_is_a_path(scn, seed, 60)


# ============================================================================ BMC
def first_violations(scn: Scenario, depth: int,
                     names: tuple[str, ...] = PROPERTIES) -> dict[str, int | None]:
    """Per property, the fewest transitions after which the executive violates it (searching
    every successor breadth-first, up to `depth`), or None: the oracle BMC must match."""
    first: dict[str, int | None] = {p: None for p in names}
    s0 = initial_state(scn)
    seen, level = {s0}, [s0]
    _state_hits(scn, s0, 0, first)
    for k in range(depth):
        nxt = []
        for s in level:
            for st, s2 in successors(scn, s):
                _step_hits(scn, s, st, s2, k + 1, first)
                if s2 not in seen:
                    seen.add(s2)
                    nxt.append(s2)
                    _state_hits(scn, s2, k + 1, first)
        level = nxt
    COUNTS["bmc oracle states"] += len(seen)
    return first


def _record(first: dict[str, int | None], name: str, k: int) -> None:
    if first[name] is None or k < first[name]:
        first[name] = k


def _state_hits(scn: Scenario, s: State, k: int, first: dict[str, int | None]) -> None:
    for name in first:
        if any(c.kind == "state" and c.concrete(scn, s) for c in claims_of(name)):
            _record(first, name, k)


def _step_hits(scn: Scenario, s: State, st: Step, s2: State, k: int,
               first: dict[str, int | None]) -> None:
    for name in first:
        if any(c.kind == "step" and c.concrete(scn, s, st, s2) for c in claims_of(name)):
            _record(first, name, k)


def _bmc_matches_the_executive(scn: Scenario, depth: int, seed: int | None,
                               names: tuple[str, ...] = PROPERTIES, label: str = "bmc") -> None:
    """BMC's first violation depths equal the breadth-first oracle's, every counterexample
    replays; with a seed (all properties), a simulated run's violations are found no later."""
    verdicts = bmc(scn, names, depth)
    got = {p: v.depth if v.status == VIOLATED else None if v.status == HOLDS_TO_DEPTH
           else v.describe() for p, v in verdicts.items()}
    want = first_violations(scn, depth, names)
    COUNTS[f"{label} scenarios"] += 1
    COUNTS[f"{label} violations"] += sum(d is not None for d in want.values())
    assert got == want, (got, want)
    for p, v in verdicts.items():
        if v.status == VIOLATED:
            _counterexample_replays(scn, p, v.trace.steps, v.trace.states)
    if seed is not None:
        _simulated_violations_are_found(scn, depth, seed, got)


def _counterexample_replays(scn: Scenario, name: str, steps: list[Step],
                            states: list[State]) -> None:
    """Independently of bmc's own replay: the steps run on the executive, reach the same
    states, and the concrete check sees the violation."""
    rep = replay(scn, steps)
    assert rep.mismatch is None, (name, rep.mismatch)
    assert rep.states == states, name
    found = check_run(scn, rep.states, rep.steps, (name,))[name]
    assert found is not None, (name, "the concrete check does not see the violation")


def _simulated_violations_are_found(scn: Scenario, depth: int, seed: int,
                                    got: dict[str, int | str | None]) -> None:
    """A random run of `depth` steps: whatever it violates, BMC violates no later."""
    run = simulate(scn, seed, max_steps=depth, scheduler="random")
    for p, hit in check_run(scn, run.states, run.steps).items():
        if hit is not None:
            k = _depth_of(scn, run, p, hit[0])
            assert isinstance(got[p], int) and got[p] <= k, (p, hit, got[p])


def _depth_of(scn: Scenario, run: Run, name: str, i: int) -> int:
    """check_run's index i is a state (depth i) or the transition out of it (depth i + 1)."""
    state_hit = any(c.kind == "state" and c.concrete(scn, run.states[i]) for c in CLAIMS[name])
    return i if state_hit else i + 1


@examples(20)
@given(scn=mixed(**SMALL), depth=st.sampled_from(range(3, 7)), seed=st.integers(0, 10_000))
def test_bmc_agrees_with_the_executive(scn: Scenario, depth: int, seed: int) -> None:
    _bmc_matches_the_executive(scn, depth, seed)


@pytest.mark.slow
@examples(60)
@given(scn=mixed(), depth=st.sampled_from(range(3, 10)), seed=st.integers(0, 10_000))
def test_bmc_agrees_with_the_executive_full_size(scn: Scenario, depth: int, seed: int) -> None:
    _bmc_matches_the_executive(scn, depth, seed)


# ============================================================================ found bugs
def _sat_with_a_tied_promise() -> Scenario:
    """Shrunk from a RandomMachineFullSize failure (tests/test_stateful.py).  Paper semantics:
    R1's G1 promises (q X) valid now; R2's G2 precondition (or (q X) (not (p X))) holds, and
    the `or`'s From ties between the promised (q X) and the true (not (p X))."""
    act = sc.ActionSpec("act1", (), (), (sc.EffectSpec("q", ("X",), True),), (1, 1))

    def goal(name: str, pre: str, promises: tuple[sc.PromiseSpec, ...]) -> sc.GoalClassSpec:
        return sc.GoalClassSpec(name, name, (("?r", "robot"),), f"(and (may-{name.lower()} ?r) {pre})",
                             None, 5, ("M1",), promises, (sc.PlanSpec((("act1", ()),)),))
    preds = tuple(sc.PredicateSpec(n, (t,)) for n, t in
                  (("p", "item"), ("q", "item"), ("may-g1", "robot"), ("may-g2", "robot")))
    spec = sc.ScenarioSpec(
        "sat-with-a-tied-promise", {"robot": ("R1", "R2"), "item": ("X",)}, preds, (act,),
        (goal("G1", "(not (p X))", (sc.PromiseSpec("q", ("X",), False, 0),)),
         goal("G2", "(or (q X) (not (p X)))", ())),
        (sc.AgentSpec("R1", "R1"), sc.AgentSpec("R2", "R2")), (),
        (("may-g1", ("R1",)), ("may-g2", ("R2",))), "(q X)", sc.Options(semantics="paper"),
        horizon=10)
    return compile_scenario(spec)


def test_a_satisfied_precondition_names_no_promiser() -> None:
    """Found by the random stateful machine (paper semantics, a satisfied `or` whose From ties
    with a promised disjunct): the encoding named the promiser as a from-goal, the executive
    none.  Fixed in encodings/transition.py commit_values."""
    scn = _sat_with_a_tied_promise()
    s = initial_state(scn)
    for st in (Step("formulate_goals", 0, (("goal", 0),)), Step("request_locks", 0)):
        s = apply_step(scn, s, st)
    for r in sorted(s.agents[0].goal.pending):      # per-mutex locks: each answer a step
        s = apply_step(scn, s, Step("grant_lock", 0, (("resource", r),)))
    s = apply_step(scn, s, Step("dispatch_goal", 0))
    _agree_at(Encoding(scn), s, "R2 formulating G2 while G1's promise is valid now")


# ============================================================================ scoped promise claims
def scoped_names(scn: Scenario) -> tuple[str, ...]:
    """promises_kept[C:i] and promises_achieved[C:i] for every class C and promise i of the
    scenario's goals, and promises_kept[C] for every class."""
    classes = {(sl.cls, len(sl.promises)) for sl in scn.slots if sl.promises}
    names = [f"{base}[{c}:{i}]" for base in ("promises_kept", "promises_achieved")
             for c, n in sorted(classes) for i in range(n)]
    return tuple(names + [f"promises_kept[{c}]" for c, _ in sorted(classes)])


@examples(15)
@given(scn=mixed(**SMALL), depth=st.sampled_from(range(3, 7)))
def test_scoped_promise_claims_bmc_agrees_with_the_executive(scn: Scenario, depth: int) -> None:
    """The symbolic form of each scoped claim fires where its concrete form does: BMC's first
    violation depth equals the breadth-first oracle's, and every counterexample replays."""
    names = scoped_names(scn)
    if names:
        _bmc_matches_the_executive(scn, depth, None, names, "scoped bmc")


@examples(25)
@given(reached=reachable_states(mixed(**SMALL), max_steps=20))
def test_scoped_promise_claims_partition_the_whole_claim(reached: Reached) -> None:
    """On every step of a walk: promises_kept (promises_achieved) is violated exactly when one
    of its scoped claims is, and each promises_kept[C] exactly when one of its C:i is."""
    scn, _, path = reached
    names = scoped_names(scn)
    s = initial_state(scn)
    for st, s2 in path:
        for base in ("promises_kept", "promises_achieved"):
            [whole] = CLAIMS[base]
            parts = [claims_of(n)[0] for n in names if n.startswith(base + "[") and ":" in n]
            hit = [bool(c.concrete(scn, s, st, s2)) for c in parts]
            COUNTS["scoped steps"] += 1
            COUNTS["scoped hits"] += any(hit)
            assert bool(whole.concrete(scn, s, st, s2)) == any(hit), (base, st, hit)
        for n in names:
            if n.startswith("promises_kept[") and ":" not in n:
                parts = [claims_of(m)[0] for m in names if m.startswith(n[:-1] + ":")]
                assert bool(claims_of(n)[0].concrete(scn, s, st, s2)) == any(
                    bool(c.concrete(scn, s, st, s2)) for c in parts), (n, st)
        s = s2
