"""Promises as timed initial literals in plan expansion (Options.til_planning, docs/cx.md §9.3).

The door scenario: robot A's goal SHUT promises the door D not open at `offset` (a 10 s
`shut`); robot B's goal PASS has the plan prep (5 s, makes B ready), pass (2 s, needs D open
at its start).  In B's planning problem A's promise is the TIL (at offset (not (open D))).
The sequential schedule starts pass at 5 + ε, and conditions are checked before the effects
of the same instant, so the TIL breaks the plan iff offset ≤ 5: with the option on, B's
PASS fails planning exactly then; with it off, B commits whatever the offset.
"""
from __future__ import annotations

from fractions import Fraction

import pytest

from promisecheck.encodings.transition import Encoding
from promisecheck.model.executive import apply_step, enabled_steps, initial_state, successors
from promisecheck.model.formula import GAnd, GAtom, GNot, GOr
from promisecheck.model.scenario import (
    ActionSpec,
    AgentSpec,
    ConditionSpec,
    EffectSpec,
    GoalClassSpec,
    Options,
    PlanSpec,
    PredicateSpec,
    PromiseSpec,
    Scenario,
    ScenarioSpec,
    compile_scenario,
)
from promisecheck.model.state import Mode, Outcome, State
from promisecheck.model.til import condition_deadline, contradicts, required_literals
from promisecheck.planning.solve import plan_goal
from promisecheck.planning.worker import PlannerProcess
from promisecheck.testing.agree import z3_successors

OPEN = ("open", ("D",))


def door(offset: int, negated: bool = True, til: bool = True, pass_needs: str = "(open D)",
         pass_objective: str | None = "(passed ?r)") -> Scenario:
    """The door scenario (module docstring); A's promise on (open D) at `offset`, negated or
    not; PASS's pass action needs `pass_needs` at start."""
    r = (("?r", "robot"),)
    actions = (
        ActionSpec("shut", r, (ConditionSpec("start", "(and (self ?r) (open D))"),),
                   (EffectSpec("open", ("D",), False),), (10, 10), 10),
        ActionSpec("prep", r, (ConditionSpec("start", "(self ?r)"),),
                   (EffectSpec("ready", ("?r",), True),), (5, 5), 5),
        ActionSpec("pass", r, (ConditionSpec("start", f"(and (self ?r) (ready ?r) {pass_needs})"),),
                   (EffectSpec("passed", ("?r",), True),), (2, 2), 2),
    )
    classes = (
        GoalClassSpec("SHUT", "SHUT", r, "(and (closer ?r) (open D))", "(not (open D))", 0, (),
                      (PromiseSpec("open", ("D",), negated, offset),),
                      (PlanSpec((("shut", ("?r",)),)),)),
        GoalClassSpec("PASS", "PASS", r, "(and (passer ?r) (not (passed ?r)))", pass_objective,
                      0, (), (), (PlanSpec((("prep", ("?r",)), ("pass", ("?r",)))),)),
    )
    preds = (PredicateSpec("self", ("robot",), False), PredicateSpec("closer", ("robot",)),
             PredicateSpec("passer", ("robot",)), PredicateSpec("open", ("door",)),
             PredicateSpec("alarm", ("door",)), PredicateSpec("ready", ("robot",)),
             PredicateSpec("passed", ("robot",)))
    agents = (AgentSpec("A", "A", (("self", ("A",)),)), AgentSpec("B", "B", (("self", ("B",)),)))
    spec = ScenarioSpec("door", {"robot": ("A", "B"), "door": ("D",)}, preds, actions, classes,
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
    from hypothesis import strategies as st
    from hypothesis.stateful import run_state_machine_as_test
    from test_stateful import EXECUTIVE_INVARIANTS, Case, machine_for, runs
    doors = {o: door(o) for o in (4, 5, 6)}
    encs = {o: Encoding(scn) for o, scn in doors.items()}
    cases = st.sampled_from(sorted(doors)).map(
        lambda o: Case(f"door{o}", doors[o], EXECUTIVE_INVARIANTS, 20, True, encs[o]))
    run_state_machine_as_test(machine_for(cases, "DoorMachine"), settings=runs(10, 20))
