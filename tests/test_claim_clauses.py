"""Every clause of every claim, concrete and symbolic, made to fail alone (issue 17).

Each case is a pair of states (and, for a step claim, a step and its next state) on the
running example (WALL-E starts M1, R2D2 cleans it from WALL-E's READY promise): `bad` has
exactly one defect, planted by hand in a state reached by a short applied-step prefix, and
`good` is the same without it — often the other side of a `<`/`<=` boundary.  The concrete
claim names the clause on `bad` and says nothing on `good`; the symbolic claim, asked of z3
on the encoded states, is true on `bad` and false on `good`.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache

import pytest
import z3

from promisecheck.encodings.layout import encode_state, state_equals
from promisecheck.encodings.transition import Encoding
from promisecheck.model.executive import apply_step, initial_state
from promisecheck.model.scenario import Options, Scenario, compile_scenario
from promisecheck.model.state import GoalRef, Mode, Phase, Promise, State, Step
from promisecheck.properties.claims import CLAIMS
from promisecheck.scenarios.catalogue import Mini, mini_spec

WALLE, R2D2 = 0, 1
START, CLEAN = 0, 1
FILLED = ("machine-in-state", ("M1", "FILLED"))
READY = ("machine-in-state", ("M1", "READY"))
AT_OUTPUT = ("robot-at", ("R2D2", "M1-OUTPUT"))
AT_BASE = ("robot-at", ("R2D2", "BASE"))
PREFIX = (Step("formulate_goals", WALLE, (("goal", START),)), Step("request_locks", WALLE),
          Step("dispatch_goal", WALLE), Step("start_action", WALLE, (("duration", 4),)),
          Step("formulate_goals", R2D2, (("goal", CLEAN),)), Step("request_locks", R2D2),
          Step("dispatch_goal", R2D2))
"""WALL-E runs start-machine (READY promised at 10); R2D2 committed to CLEAN from it."""


@cache
def scenario(**options: object) -> Scenario:
    """The running example with atomic locks: PREFIX takes each goal's locks in one step (the
    per-mutex answers are cross-checked elsewhere: tests/test_mutual_rejection.py, the
    stateful and one-step agreement tests)."""
    return compile_scenario(mini_spec("clauses", Mini(options=Options(**{"locks": "atomic", **options}))))


_ENCODINGS: dict[int, Encoding] = {}


def encoding(scn: Scenario) -> Encoding:
    """One encoding per scenario (scenarios are not hashable; `scenario` keeps them alive)."""
    if id(scn) not in _ENCODINGS:
        _ENCODINGS[id(scn)] = Encoding(scn)
    return _ENCODINGS[id(scn)]


def dispatched(scn: Scenario) -> State:
    s = initial_state(scn)
    for st in PREFIX:
        s = apply_step(scn, s, st)
    return s


def set_goal(s: State, a: int, **changes: object) -> State:
    agents = list(s.agents)
    agents[a] = replace(agents[a], goal=replace(agents[a].goal, **changes))
    return replace(s, agents=tuple(agents))


def set_agent(s: State, a: int, **changes: object) -> State:
    agents = list(s.agents)
    agents[a] = replace(agents[a], **changes)
    return replace(s, agents=tuple(agents))


def facts(s: State, drop: tuple = (), add: tuple = ()) -> State:
    return replace(s, shared_facts=(s.shared_facts - set(drop)) | set(add))


@dataclass(frozen=True)
class Case:
    """One clause: the claim, a state (or transition) with one defect and one without."""
    claim: str
    kind: str
    fragment: str
    scn: Scenario
    bad: tuple
    good: tuple


def concrete(case: Case, point: tuple) -> str | None:
    [claim] = [c for c in CLAIMS[case.claim] if c.kind == case.kind]
    return claim.concrete(case.scn, *point)


def symbolic(case: Case, point: tuple) -> bool:
    """Is the claim's symbolic 'bad' term true on the encoded state(s) and step?"""
    [claim] = [c for c in CLAIMS[case.claim] if c.kind == case.kind]
    enc = encoding(case.scn)
    solver = z3.Solver()
    solver.add(state_equals(enc.sv(0), encode_state(enc.lay, point[0])))
    if case.kind == "step":
        solver.add(enc.step_equals(0, point[1]))
        solver.add(state_equals(enc.sv(1), encode_state(enc.lay, point[2])))
    solver.add(claim.symbolic(enc, 0))
    result = solver.check()
    assert result != z3.unknown, solver.reason_unknown()
    return result == z3.sat


# --- the states -----------------------------------------------------------------------------

def waiting_for_collect(scn: Scenario, now: int, ready: bool = False) -> State:
    """R2D2 at M1-OUTPUT, its collect (plan step 1) waiting since 0; M1 READY or FILLED."""
    s = set_goal(dispatched(scn), R2D2, pos=1, waiting_since=0)
    s = facts(s, drop=(AT_BASE, FILLED, READY), add=(AT_OUTPUT, READY if ready else FILLED))
    return replace(s, now=now)


def deadlock_cases() -> list[Case]:
    """WALL-E is stalled without a goal; R2D2's collect waits for READY with no timeout and no
    promise ahead (t = 50, past its IDLE promise at 40)."""
    scn = scenario()
    def state(ready: bool) -> State:
        s = waiting_for_collect(scn, 50, ready)
        s = set_agent(s, WALLE, goal=None, phase=Phase.STALLED)
        return replace(s, locks=frozenset({("C2", R2D2)}))
    return [Case("deadlock_freedom", "state", "deadlock at t=50", scn, (state(False),),
                 (state(True),))]


def acyclic_cases() -> list[Case]:
    """Wait-for cycles of 'formulated from its promise' edges, of 'waits for' edges, and mixed;
    each without its closing edge is a path, not a cycle; only COMMITTED or DISPATCHED goals
    wait for resources."""
    scn = scenario()
    s = dispatched(scn)   # R2D2 → WALL-E: CLEAN was formulated from WALL-E's promise
    walle_ref, r2d2_ref = GoalRef(WALLE, START, 0), GoalRef(R2D2, CLEAN, 0)
    assert s.agents[R2D2].goal.from_goals == {walle_ref}, s.agents[R2D2].goal
    both = set_goal(s, WALLE, from_goals=frozenset({r2d2_ref}))
    committed = set_goal(set_goal(s, R2D2, from_goals=frozenset()), WALLE, mode=Mode.COMMITTED,
                         required=frozenset({"M1", "C2"}))
    waits_both = set_goal(committed, R2D2, mode=Mode.COMMITTED, required=frozenset({"C2", "M1"}))
    mixed = set_goal(s, WALLE, mode=Mode.COMMITTED, required=frozenset({"M1", "C2"}))
    return [Case("promise_graph_acyclic", "state", "formulated from its promise", scn, (both,), (s,)),
            Case("promise_graph_acyclic", "state", "waits for", scn, (waits_both,), (committed,)),
            Case("promise_graph_acyclic", "state", "waits for", scn, (waits_both,),
                 (set_goal(set_goal(waits_both, R2D2, mode=Mode.EXPANDED), WALLE,
                           mode=Mode.SELECTED),)),
            Case("promise_graph_acyclic", "state", "(waits for C2)", scn, (mixed,),
                 (set_goal(s, WALLE, mode=Mode.COMMITTED, required=frozenset({"M1"})),))]


def timeout_state_cases() -> list[Case]:
    """Waits past its timeout (now > waiting_since + 30, not at it), a dangling promise (an
    orphan whose valid-at is now, not one second ago), a leaked lock."""
    scn = scenario(pending_timeout=30)
    past = waiting_for_collect(scn, 31)
    kept = scenario(pending_timeout=30, bug_keep_promises_on_failure=True)  # orphans exist
    orphan = Promise(GoalRef(WALLE, START, 0), 0, READY, False, 20, False)
    base = replace(dispatched(kept), now=20)
    dangling = set_agent(base, WALLE, orphans=frozenset({orphan}))
    expired = set_agent(base, WALLE, orphans=frozenset({replace(orphan, valid_at=19)}))
    leaked = replace(dispatched(scn), locks=dispatched(scn).locks | {("PROMISE-M1", R2D2)})
    return [Case("timeout_soundness", "state", "waits past its timeout", scn, (past,),
                 (waiting_for_collect(scn, 30),)),
            Case("timeout_soundness", "state", "waits past its timeout", scn, (past,),
                 (waiting_for_collect(scn, 31, ready=True),)),
            Case("timeout_soundness", "state", "waits past its timeout", scn, (past,),
                 (set_agent(past, R2D2, phase=Phase.STALLED),)),
            Case("timeout_soundness", "state", "waits past its timeout", scn, (past,),
                 (set_goal(past, R2D2, running=True, ends_at=40),)),
            Case("timeout_soundness", "state", "dangling promise", kept, (dangling,), (expired,)),
            Case("timeout_soundness", "state", "leaked lock PROMISE-M1", scn, (leaked,),
                 (dispatched(scn),)),
            Case("timeout_soundness", "state", "leaked lock C2", scn,
                 (set_agent(dispatched(scn), R2D2, goal=None),),
                 (set_agent(replace(dispatched(scn), locks=frozenset({("M1", WALLE)})), R2D2,
                            goal=None),))]


def timeout_step_cases() -> list[Case]:
    """An action started while its precondition is false; a goal timed out at (not after) the
    promised time it was formulated from."""
    scn = scenario(pending_timeout=30)
    start = Step("start_action", R2D2, (("duration", 2),))
    def started(ready: bool) -> tuple:
        s = waiting_for_collect(scn, 12, ready)
        return (s, start, set_goal(s, R2D2, running=True, ends_at=15))
    timeout = Step("timeout_action", R2D2)
    def timed_out(now: int, **goal: object) -> tuple:
        s = set_goal(waiting_for_collect(scn, now), R2D2, waiting_since=now - 30, **goal)
        return (s, timeout, set_goal(s, R2D2, mode=Mode.FINISHED))
    return [Case("timeout_soundness", "step", "started while its precondition is false", scn,
                 started(False), started(True)),
            Case("timeout_soundness", "step", "before the promised time 40", scn,
                 timed_out(40, promised_from=40), timed_out(41, promised_from=40)),
            Case("timeout_soundness", "step", "before the promised time 40", scn,
                 timed_out(40, promised_from=40), timed_out(40, promised_from=40,
                                                            promise_based=False))]


def exclusive_cases() -> list[Case]:
    scn = scenario()
    s = dispatched(scn)
    return [Case("resources_held_exclusively", "state", "M1 held by", scn,
                 (set_goal(s, R2D2, acquired=frozenset({"C2", "M1"})),), (s,))]


def lifecycle_cases() -> list[Case]:
    """DISPATCHED → COMMITTED is no CX transition; DISPATCHED → FINISHED(COMPLETED) is."""
    scn = scenario()
    s = waiting_for_collect(scn, 12, ready=True)
    step = Step("complete_goal", R2D2)
    back = set_goal(s, R2D2, mode=Mode.COMMITTED)
    done = apply_step(scn, set_goal(s, R2D2, pos=3), step)
    return [Case("lifecycle_legal", "step", "DISPATCHED(UNKNOWN) → COMMITTED(UNKNOWN)", scn,
                 (s, step, back), (set_goal(s, R2D2, pos=3), step, done))]


def kept_cases() -> list[Case]:
    """WALL-E's READY@10: time passing 10 while M1 is FILLED (not reaching it: 9 → 10); WALL-E
    completing at 10 with M1 FILLED (at 11 its promise is gone)."""
    scn = scenario()
    def advance(now: int, to: int, ready: bool = False) -> tuple:
        s = facts(replace(dispatched(scn), now=now), drop=(FILLED, READY),
                  add=(READY if ready else FILLED,))
        return (s, Step("advance_time", None, (("to", to),)), replace(s, now=to))
    done = Step("complete_goal", WALLE)
    def completed(now: int, ready: bool = False) -> tuple:
        s = facts(replace(set_goal(dispatched(scn), WALLE, pos=1, running=False, ends_at=-1),
                          now=now), drop=(FILLED, READY), add=(READY if ready else FILLED,))
        return (s, done, set_goal(s, WALLE, mode=Mode.FINISHED))
    stalled = advance(10, 11)
    stalled = tuple(set_agent(x, WALLE, phase=Phase.STALLED) if isinstance(x, State) else x
                    for x in stalled)
    return [Case("promises_kept", "step", "not in effect at its valid-at", scn,
                 advance(10, 11), advance(9, 10)),
            Case("promises_kept", "step", "not in effect at its valid-at", scn,
                 advance(10, 11), advance(10, 11, ready=True)),
            Case("promises_kept", "step", "not in effect at its valid-at", scn,
                 advance(10, 11), stalled),
            Case("promises_kept", "step", "withdrawing its promise", scn,
                 completed(10), completed(11)),
            Case("promises_kept", "step", "withdrawing its promise", scn,
                 completed(10), completed(10, ready=True))]


CASES = (deadlock_cases() + acyclic_cases() + timeout_state_cases() + timeout_step_cases()
         + exclusive_cases() + lifecycle_cases() + kept_cases())


def _id(case: Case) -> str:
    return f"{case.claim}-{case.kind}-{case.fragment}"


@pytest.mark.parametrize("case", CASES, ids=[f"{i}-{_id(c)}" for i, c in enumerate(CASES)])
def test_concrete_clause_fails_alone(case: Case) -> None:
    got = concrete(case, case.bad)
    assert got is not None and case.fragment in got, (got, case.fragment)
    clean = concrete(case, case.good)
    assert clean is None, clean


@pytest.mark.parametrize("case", CASES, ids=[f"{i}-{_id(c)}" for i, c in enumerate(CASES)])
def test_symbolic_clause_fails_alone(case: Case) -> None:
    got = (symbolic(case, case.bad), symbolic(case, case.good))
    assert got == (True, False), (got, case.fragment)


# --- do-not-invalidate promises: cx keeps them, so they are judged at their valid-at ---------

def dni_scenario(semantics: str, **options: object) -> Scenario:
    """The running example with WALL-E's READY promise marked do-not-invalidate."""
    spec = mini_spec("dni", Mini(options=Options(semantics=semantics, **{"locks": "atomic", **options})))
    start = spec.goal_classes[0]
    promises = tuple(replace(p, dni=True) for p in start.promises)
    classes = (replace(start, promises=promises),) + spec.goal_classes[1:]
    return compile_scenario(replace(spec, goal_classes=classes))


def _completed_unkept(scn: Scenario) -> tuple:
    s = set_goal(dispatched(scn), WALLE, pos=1, running=False, ends_at=-1)
    s = replace(s, now=10)
    return (s, Step("complete_goal", WALLE), set_goal(s, WALLE, mode=Mode.FINISHED))


@pytest.mark.parametrize("semantics,violated", [("cx", False), ("paper", True)])
def test_completion_withdrawing_a_dni_promise(semantics: str, violated: bool) -> None:
    """WALL-E completes at 10 with M1 still FILLED: under cx its do-not-invalidate READY@10
    lives on (and is judged at 10), under paper it is withdrawn unkept."""
    scn = dni_scenario(semantics)
    case = Case("promises_kept", "step", "withdrawing its promise", scn, (), ())
    point = _completed_unkept(scn)
    got = (concrete(case, point) is not None, symbolic(case, point))
    assert got == (violated, violated), (semantics, got)


def test_dni_orphan_in_cx_is_not_dangling() -> None:
    scn = dni_scenario("cx", pending_timeout=30)
    orphan = Promise(GoalRef(WALLE, START, 0), 0, READY, False, 20, True)
    s = set_agent(replace(dispatched(scn), now=20), WALLE, orphans=frozenset({orphan}))
    case = Case("timeout_soundness", "state", "dangling promise", scn, (), ())
    got = (concrete(case, (s,)), symbolic(case, (s,)))
    assert got == (None, False), got
