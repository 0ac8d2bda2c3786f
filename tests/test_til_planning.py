"""Promises as timed initial literals in plan expansion (Options.til_planning, docs/cx.md §9.3).

The door scenario: robot A's goal SHUT promises the door D not open at `offset` (a 10 s
`shut`); robot B's goal PASS has the plan prep (5 s, makes B ready), pass (2 s, needs D open
at its start).  In B's planning problem A's promise is the TIL (at offset (not (open D))).
The sequential schedule starts pass at 5 + ε, and conditions are checked before the effects
of the same instant, so the TIL breaks the plan iff offset ≤ 5: with the option on, B's
PASS fails planning exactly then; with it off, B commits whatever the offset.
"""
from __future__ import annotations

from dataclasses import replace
from fractions import Fraction

import pytest
from hypothesis import event, given
from hypothesis import strategies as st
from test_random_scenarios import (
    _bmc_matches_the_executive,
    _one_step_agreement,
    _run_is_a_path,
    examples,
)

from promisecheck.encodings.transition import Encoding
from promisecheck.model import scenario as sc
from promisecheck.model.executive import (
    apply_step,
    choose_plan,
    enabled_steps,
    initial_state,
    successors,
)
from promisecheck.model.formula import GAnd, GAtom, GNot, GOr
from promisecheck.model.scenario import Options, Scenario, compile_scenario
from promisecheck.model.state import Mode, Outcome, State
from promisecheck.model.til import condition_deadline, contradicts, required_literals
from promisecheck.planning.solve import plan_goal
from promisecheck.planning.worker import PlannerProcess
from promisecheck.testing.agree import z3_successors
from promisecheck.testing.strategies import options, reachable_states, scenario_specs

OPEN = ("open", ("D",))


def door(offset: int, negated: bool = True, til: bool = True, pass_needs: str = "(open D)",
         pass_objective: str | None = "(passed ?r)", when: str = "start") -> Scenario:
    """The door scenario (module docstring); A's promise on (open D) at `offset`, negated or
    not; PASS's pass action needs `pass_needs` at start (or `when`: "all", "end")."""
    r = (("?r", "robot"),)
    actions = (
        sc.ActionSpec("shut", r, (sc.ConditionSpec("start", "(and (self ?r) (open D))"),),
                   (sc.EffectSpec("open", ("D",), False),), (10, 10), 10),
        sc.ActionSpec("prep", r, (sc.ConditionSpec("start", "(self ?r)"),),
                   (sc.EffectSpec("ready", ("?r",), True),), (5, 5), 5),
        sc.ActionSpec("pass", r, (sc.ConditionSpec("start", "(and (self ?r) (ready ?r))"),
                               sc.ConditionSpec(when, pass_needs)),
                   (sc.EffectSpec("passed", ("?r",), True),), (2, 2), 2),
    )
    classes = (
        sc.GoalClassSpec("SHUT", "SHUT", r, "(and (closer ?r) (open D))", "(not (open D))", 0, (),
                      (sc.PromiseSpec("open", ("D",), negated, offset),),
                      (sc.PlanSpec((("shut", ("?r",)),)),)),
        sc.GoalClassSpec("PASS", "PASS", r, "(and (passer ?r) (not (passed ?r)))", pass_objective,
                      0, (), (), (sc.PlanSpec((("prep", ("?r",)), ("pass", ("?r",)))),)),
    )
    preds = (sc.PredicateSpec("self", ("robot",), False), sc.PredicateSpec("closer", ("robot",)),
             sc.PredicateSpec("passer", ("robot",)), sc.PredicateSpec("open", ("door",)),
             sc.PredicateSpec("alarm", ("door",)), sc.PredicateSpec("ready", ("robot",)),
             sc.PredicateSpec("passed", ("robot",)))
    agents = (sc.AgentSpec("A", "A", (("self", ("A",)),)), sc.AgentSpec("B", "B", (("self", ("B",)),)))
    spec = sc.ScenarioSpec("door", {"robot": ("A", "B"), "door": ("D",)}, preds, actions, classes,
                        agents, (OPEN,), (("closer", ("A",)), ("passer", ("B",))),
                        "(passed B)", Options(til_planning=til), horizon=60,
                        source="tests:door")
    return compile_scenario(spec)


def _step(scn: Scenario, s: State, name: str, agent: int) -> State:
    st = next(x for x in enabled_steps(scn, s) if x.name == name and x.agent == agent)
    return apply_step(scn, s, st)


def promised_then_planned(scn: Scenario) -> tuple[State, State]:
    """A formulates and dispatches SHUT at 0 (its promise is active), then B formulates PASS:
    (the state before B's commit, the state after)."""
    s = _step(scn, initial_state(scn), "formulate_goals", 0)
    s = _step(scn, s, "dispatch_goal", 0)
    return s, _step(scn, s, "formulate_goals", 1)


def b_goal(s: State) -> tuple[Mode, Outcome]:
    g = s.agents[1].goal
    return g.mode, g.outcome


FAILED = (Mode.FINISHED, Outcome.FAILED)
COMMITTED = (Mode.COMMITTED, Outcome.UNKNOWN)


@pytest.mark.parametrize("offset,want", [(0, FAILED), (4, FAILED), (5, FAILED), (6, COMMITTED),
                                         (9, COMMITTED)])
def test_a_promise_due_before_pass_starts_fails_planning(offset: int, want: tuple) -> None:
    """Blocked iff offset ≤ 5 (pass starts at 5 + ε; offset 5 is the boundary, offset 0 a
    promise already due, written into the planner's :init)."""
    scn = door(offset)
    _, after = promised_then_planned(scn)
    got = b_goal(after)
    assert got == want, (offset, got, want)


@pytest.mark.parametrize("when", ["all", "end"])
@pytest.mark.parametrize("offset,want", [(7, FAILED), (8, COMMITTED)])
def test_an_over_all_or_at_end_condition_lasts_to_the_action_end(when: str, offset: int,
                                                                 want: tuple) -> None:
    """pass runs from 5 + ε to 7 + ε: a TIL at 7 is inside the interval (blocked); one at 8
    is after the end, and one exactly at an interval's end would not break it (the first
    action's case, test_condition_deadlines_at_the_boundaries)."""
    _, after = promised_then_planned(door(offset, when=when))
    got = b_goal(after)
    assert got == want, (when, offset, got, want)


def test_without_the_option_the_plan_library_ignores_tils() -> None:
    scn = door(3, til=False)
    _, after = promised_then_planned(scn)
    assert b_goal(after) == COMMITTED
    assert all(p.til_needs == () for s in scn.slots for p in s.plans)


def test_a_promise_of_the_needed_literal_itself_does_not_block() -> None:
    """A positive promise on (open D) promises what pass needs, not its complement."""
    scn = door(3, negated=False)
    _, after = promised_then_planned(scn)
    assert b_goal(after) == COMMITTED


def test_a_negative_condition_is_broken_by_a_positive_promise() -> None:
    """pass needs (not (open D)) here; A promising (open D) true at 3 ≤ 5 breaks it, a negated
    promise does not."""
    _, after = promised_then_planned(door(3, negated=False, pass_needs="(not (open D))"))
    assert b_goal(after) == FAILED
    _, after = promised_then_planned(door(3, negated=True, pass_needs="(not (open D))"))
    assert b_goal(after) == COMMITTED


def test_a_plan_without_a_planner_call_is_never_blocked() -> None:
    """A class without objective has a fixed plan (START-MACHINE): no TILs, no needs."""
    scn = door(3, pass_objective=None)
    _, after = promised_then_planned(scn)
    assert b_goal(after) == COMMITTED


def test_condition_deadlines_at_the_boundaries() -> None:
    """starts = PDDL durations before each action: [0, 5, 7] for prep (5), pass (2)."""
    starts = [Fraction(0), Fraction(5), Fraction(7)]
    got = [condition_deadline(0, starts, "start"), condition_deadline(1, starts, "start"),
           condition_deadline(0, starts, "all"), condition_deadline(1, starts, "end"),
           condition_deadline(1, [Fraction(0), Fraction(5, 2), Fraction(9, 2)], "start")]
    want = [0, 5, 4, 7, 2]
    assert got == want, (got, want)


def test_contradicts_by_sign_and_time() -> None:
    need = (OPEN, True, 5)
    got = [contradicts(need, OPEN, True, t, 10) for t in (8, 15, 16)]
    assert got == [True, True, False], got     # already due (8 < now), boundary, past it
    assert not contradicts(need, OPEN, False, 12, 10)
    assert not contradicts(need, ("open", ("E",)), True, 12, 10)


def test_required_literals_are_the_conjunctive_ones() -> None:
    a, b = GAtom(("p", ())), GAtom(("q", ()))
    got = required_literals(GAnd((a, GNot(b), GOr((a, b)))))
    assert got == {(("p", ()), True), (("q", ()), False)}, got


@pytest.mark.parametrize("offset", [5, 6])
def test_executive_and_encoding_agree_on_the_commit(offset: int) -> None:
    """One-step agreement in the state before B's commit (the rule decides it) and after."""
    scn = door(offset)
    before, after = promised_then_planned(scn)
    enc = Encoding(scn)
    for s in (before, after):
        got, want = z3_successors(enc, s), set(successors(scn, s))
        assert got == want, sorted(st.label(scn.agents) for st, _ in got ^ want)


PLANNERS = ("kairos", "aries", "tamer")


@pytest.mark.parametrize("planner", PLANNERS)
def test_the_real_planners_agree_with_the_rule_on_the_door(planner: str) -> None:
    """B's planning problem with A's promise as the TIL (at offset (not (open D))): no plan at
    offset 5 (pass cannot start before 5 + ε), a plan at 6 (pass at 5 + ε < 6), as the rule
    says.  Each planner separates by its own ε (0.001, 0.1, 0.01), all below 1 s."""
    proc = PlannerProcess()
    try:
        for offset, want in ((5, False), (6, True)):
            scn = door(offset)
            before, after = promised_then_planned(scn)
            rule_plans = b_goal(after) == COMMITTED
            res = plan_goal(scn, before, 1, scn.agent_slots[1][0], planner, 10.0, process=proc)
            got = res.status == "plan"
            assert (got, rule_plans) == (want, want), (planner, offset, res.status, res.message)
    finally:
        proc.close()


def test_the_stateful_machine_on_the_door_with_the_option_on() -> None:
    """tests/test_stateful.py's machine (one rule per step, z3 asked about every transition
    and every other successor) on the door around the boundary, option on."""
    from hypothesis.stateful import run_state_machine_as_test
    from test_stateful import EXECUTIVE_INVARIANTS, Case, machine_for, runs
    doors = {o: door(o) for o in (4, 5, 6)}
    encs = {o: Encoding(scn) for o, scn in doors.items()}
    cases = st.sampled_from(sorted(doors)).map(
        lambda o: Case(f"door{o}", doors[o], EXECUTIVE_INVARIANTS, 20, True, encs[o]))
    run_state_machine_as_test(machine_for(cases, "DoorMachine"), settings=runs(10, 20))


@st.composite
def til_specs(draw: st.DrawFn) -> sc.ScenarioSpec:
    """A random scenario (testing/strategies.py; half of them built for the handover, where
    G2 is formulated from G1's promise) with the option on, one goal class (G2 in a handover
    scenario) made a planner class by giving it an objective, and G1, formulable at time 0,
    given a promise on the complement of a literal that class's plan needs, at an offset
    around its deadline: the TIL rule then decides some commits."""
    opts = options().map(lambda o: replace(o, til_planning=True, use_promises=True))
    handover = draw(st.booleans(), label="handover")
    spec = draw(scenario_specs(option_strategy=opts, max_goal_classes=3, handover=handover))
    classes = list(spec.goal_classes)
    i = 1 if handover else draw(st.integers(0, len(classes) - 1), label="planner class")
    classes[i] = replace(classes[i], objective=classes[i].objective or classes[i].precondition)
    spec = replace(spec, goal_classes=tuple(classes))
    needs = sorted({n for sl in compile_scenario(spec).slots if sl.cls == classes[i].name
                    for p in sl.plans for n in p.til_needs if not n[0][0].startswith("may-")})
    if not needs:
        return spec
    (pred, args), positive, deadline = draw(st.sampled_from(needs), label="broken need")
    j = 0   # G1, which the strategies make formulable at time 0
    offset = draw(st.integers(0, deadline + 2), label="offset")
    classes[j] = replace(classes[j], promises=classes[j].promises + (
        sc.PromiseSpec(pred, args, positive, offset),))
    return replace(spec, goal_classes=tuple(classes))


def rule_decided_states(scn: Scenario, depth: int = 4, cap: int = 300) -> list[State]:
    """States within `depth` steps (breadth-first over the executive, at most `cap`) in which
    some enabled commit gets another plan (or none) because of the rule."""
    off = scn.with_options(til_planning=False)
    seen, frontier, out = {initial_state(scn)}, [initial_state(scn)], []
    for _ in range(depth + 1):
        nxt = []
        for s in frontier:
            if any(choose_plan(scn, s, st_.agent, scn.slots[st_.arg("goal")])
                   != choose_plan(off, s, st_.agent, off.slots[st_.arg("goal")])
                   for st_ in enabled_steps(scn, s) if st_.name in COMMITS):
                out.append(s)
            for _, s2 in successors(scn, s):
                if s2 not in seen and len(seen) < cap:
                    seen.add(s2)
                    nxt.append(s2)
        frontier = nxt
    return out


COMMITS = ("formulate_goals", "retry_next_child")


def _planted_conflict_cross_checks(data: st.DataObject, seed: int, depth: int) -> None:
    """tests/test_random_scenarios.py's three cross-checks (one-step agreement along a walk
    and in every state within 4 steps where the rule decides a commit, a simulated run as a
    path of the encoding, BMC against the executive) where the rule matters."""
    scn = compile_scenario(data.draw(til_specs(), label="scenario"))
    _one_step_agreement(data.draw(reachable_states(scn, max_steps=12), label="walk"))
    decided = rule_decided_states(scn)
    event(f"states where the rule decides a commit: {min(len(decided), 5)}{'+' if len(decided) > 5 else ''}")
    if decided:
        enc = Encoding(scn)
        for s in decided[:5]:
            got, want = z3_successors(enc, s), set(successors(scn, s))
            assert got == want, sorted(x.label(scn.agents) for x, _ in got ^ want)
    _run_is_a_path(scn, seed, 15)
    _bmc_matches_the_executive(scn, depth, seed)


@examples(8)
@given(data=st.data(), seed=st.integers(0, 10_000), depth=st.sampled_from(range(3, 5)))
def test_random_scenarios_with_a_planted_til_conflict(data: st.DataObject, seed: int,
                                                      depth: int) -> None:
    _planted_conflict_cross_checks(data, seed, depth)


@pytest.mark.slow
@examples(100)
@given(data=st.data(), seed=st.integers(0, 10_000), depth=st.sampled_from(range(3, 6)))
def test_random_scenarios_with_a_planted_til_conflict_more(data: st.DataObject, seed: int,
                                                           depth: int) -> None:
    """About one example in ten has states where the rule decides a commit (measured with
    --hypothesis-show-statistics), so the slow tier runs many."""
    _planted_conflict_cross_checks(data, seed, depth)
