"""Step arguments, configuration paths and initial values the random tests rarely reach
(issue 17): each asserts the executive's behaviour through its public steps and guards, and
that the encoding's successors are the executive's on the same states."""
from __future__ import annotations

from dataclasses import FrozenInstanceError, replace

import pytest

from promisecheck.encodings.transition import Encoding
from promisecheck.model.errors import IllegalStep
from promisecheck.model.executive import (
    apply_step,
    enabled_steps,
    initial_state,
    is_enabled,
    next_event,
    promises,
    successors,
)
from promisecheck.model.scenario import Options, Scenario, compile_scenario
from promisecheck.model.state import GoalRef, Mode, Outcome, Phase, Promise, State, Step
from promisecheck.scenarios.catalogue import Mini, mini_spec
from promisecheck.testing.agree import z3_successors

WALLE, R2D2 = 0, 1
START, CLEAN = 0, 1
PROMISER = (Step("formulate_goals", WALLE, (("goal", START),)), Step("request_locks", WALLE),
            Step("dispatch_goal", WALLE))
DEPENDENT = Step("formulate_goals", R2D2, (("goal", CLEAN),))
CONFIGURATIONS = {
    "cx": Options(),
    "paper": Options(semantics="paper"),
    "dec2021": Options(promise_resources=False),
    "dec2021-paper": Options(semantics="paper", promise_resources=False),
    "no-promises": Options(use_promises=False),
    "no-replication": Options(replicate_promises=False),
}


def scenario(options: Options, **knobs: object) -> Scenario:
    """The running example with atomic locks (the hand-written step sequences take a goal's
    locks in one request_locks; per-mutex answers are cross-checked elsewhere)."""
    options = replace(options, locks="atomic")
    return compile_scenario(mini_spec("steps", Mini(clean_needs_machine=True, options=options,
                                                    **knobs)))


def run(scn: Scenario, steps: tuple[Step, ...]) -> list[State]:
    states = [initial_state(scn)]
    for st in steps:
        states.append(apply_step(scn, states[-1], st))
    return states


def set_agent(s: State, a: int, **changes: object) -> State:
    agents = list(s.agents)
    agents[a] = replace(agents[a], **changes)
    return replace(s, agents=tuple(agents))


# --- guards on step arguments ---------------------------------------------------------------

@pytest.mark.parametrize("agent", [None, -1, 2, 7])
@pytest.mark.parametrize("name,choice", [
    ("request_locks", ()), ("formulate_goals", (("goal", START),)),
    ("retry_next_child", (("goal", START),)), ("acquire_delayed", (("resource", "M1"),)),
    ("start_action", (("duration", 4),)), ("stall_agent", ())])
def test_out_of_range_agent_is_never_enabled(agent, name: str, choice: tuple) -> None:
    scn = scenario(Options(), may_stall=("WALL-E", "R2D2"))
    s = initial_state(scn)
    step = Step(name, agent, choice)
    assert not is_enabled(scn, s, step), step
    with pytest.raises(IllegalStep):
        apply_step(scn, s, step)


def test_in_range_agent_steps_are_enabled() -> None:
    """The same guards say yes to agents 0 and 1 when their step is due."""
    scn = scenario(Options())
    s = initial_state(scn)
    assert is_enabled(scn, s, Step("formulate_goals", WALLE, (("goal", START),)))
    assert not is_enabled(scn, s, Step("formulate_goals", WALLE, (("goal", CLEAN),)))
    s = run(scn, PROMISER + (DEPENDENT,))[-1]
    assert is_enabled(scn, s, Step("request_locks", R2D2)), enabled_steps(scn, s)
    assert is_enabled(scn, s, Step("start_action", WALLE, (("duration", 4),)))
    assert not is_enabled(scn, s, Step("start_action", WALLE, (("duration", 3),)))
    assert not is_enabled(scn, s, Step("start_action", WALLE, (("duration", 5),)))


def test_advance_time_must_jump_to_the_next_event() -> None:
    scn = scenario(Options())
    s = run(scn, PROMISER + (Step("start_action", WALLE, (("duration", 4),)),))[-1]
    s = set_agent(s, R2D2, phase=Phase.CYCLE_WAIT)
    due = next_event(scn, s)
    assert due is not None and due > s.now, (due, s.now)
    assert is_enabled(scn, s, Step("advance_time", None, (("to", due),)))
    for wrong in (due - 1, due + 1):
        assert not is_enabled(scn, s, Step("advance_time", None, (("to", wrong),))), wrong


# --- the delayed resources under every configuration ----------------------------------------

@pytest.mark.parametrize("config,required,delayed", [
    ("cx", {"C2", "PROMISE-C2", "PROMISE-M1"}, {"M1"}),
    ("paper", {"C2", "PROMISE-M1"}, {"M1"}),
    ("dec2021", {"C2", "M1"}, set()),
    ("dec2021-paper", {"C2", "M1"}, set()),
])
def test_dependent_goal_resources(config: str, required: set, delayed: set) -> None:
    """R2D2 commits to CLEAN from WALL-E's READY promise: with promise resources (Apr-2022)
    M1 is delayed behind PROMISE-M1; without them (Dec-2021) it needs M1 itself, which WALL-E
    holds, so it is rejected."""
    scn = scenario(CONFIGURATIONS[config])
    s = run(scn, PROMISER + (DEPENDENT,))[-1]
    g = s.agents[R2D2].goal
    got = (g.promise_based, g.promised_from, set(g.required), set(g.delayed), set(g.from_goals))
    want = (True, 10, required, delayed, {GoalRef(WALLE, START, 0)})
    assert got == want, (got, want)
    rejected = is_enabled(scn, s, Step("reject_goal", R2D2))
    assert rejected == (not delayed), (rejected, enabled_steps(scn, s))


@pytest.mark.parametrize("config", list(CONFIGURATIONS))
def test_encoding_agrees_along_the_handover(config: str) -> None:
    """One-step agreement on every state of the promise-dependent prefix, in each
    configuration (the random walks rarely pick Dec-2021 with a promise-based goal)."""
    scn = scenario(CONFIGURATIONS[config])
    enc = Encoding(scn)
    s = initial_state(scn)
    for _ in range(7):
        want = set(successors(scn, s))
        got = z3_successors(enc, s)
        assert got == want, (config, s.now, sorted(x.label() for x, _ in got ^ want))
        s = sorted(want, key=lambda x: (x[0].agent != R2D2, x[0].label()))[0][1]


# --- initial values at commit ---------------------------------------------------------------

def _retrying(scn: Scenario, now: int, burst_at: int) -> State:
    """R2D2 retries CLEAN at `now`; its TRY-ALL's formulation burst was at `burst_at`."""
    s = run(scn, PROMISER)[-1]
    s = set_agent(s, R2D2, phase=Phase.RETRYING, candidates=frozenset({CLEAN}),
                  burst_at=burst_at)
    return replace(s, now=now)


@pytest.mark.parametrize("burst_at", [0, 3])
def test_retried_sibling_keeps_its_formulation_time(burst_at: int) -> None:
    scn = scenario(Options())
    s = _retrying(scn, 5, burst_at)
    step = Step("retry_next_child", R2D2, (("goal", CLEAN),))
    assert is_enabled(scn, s, step)
    assert not is_enabled(scn, s, Step("retry_next_child", R2D2, (("goal", START),)))
    g = apply_step(scn, s, step).agents[R2D2].goal
    got = (g.formulated_at, g.mode, g.promise_based)
    assert got == (burst_at, Mode.COMMITTED, True), got


def test_retried_sibling_without_burst_is_formulated_now() -> None:
    scn = scenario(Options())
    s = _retrying(scn, 5, -1)
    g = apply_step(scn, s, Step("retry_next_child", R2D2, (("goal", CLEAN),))).agents[R2D2].goal
    assert g.formulated_at == 5, g


def test_formulation_records_the_burst_and_the_siblings() -> None:
    scn = scenario(Options(), starters=("WALL-E", "R2D2"), cleaners=("WALL-E", "R2D2"))
    s = run(scn, PROMISER)[-1]
    s = replace(s, now=2)
    passing = [st for st in enabled_steps(scn, s) if st.name == "formulate_goals"
               and st.agent == R2D2]
    assert len(passing) == 2, passing
    s2 = apply_step(scn, s, passing[0])
    ag = s2.agents[R2D2]
    got = (ag.burst_at, ag.phase, ag.goal.formulated_at, len(ag.candidates))
    assert got == (2, Phase.ACTIVE, 2, 1), got


@pytest.mark.parametrize("agent,want", [(0, "WALL-E"), (1, "R2D2"), (-1, "-1"), (2, "2")])
def test_step_label_names_only_agents_that_exist(agent: int, want: str) -> None:
    """An out-of-range agent is shown as its number, not as another agent's name."""
    got = Step("request_locks", agent).label(("WALL-E", "R2D2"))
    assert got == f"request_locks({want})", got


# --- durations, promise expiry, retries, releases -------------------------------------------

def test_start_action_takes_any_duration_in_its_range() -> None:
    """start-machine may take 3 to 5 s: each is a start_action step, 2 and 6 are not."""
    spec = mini_spec("durations", Mini(options=Options(locks="atomic")))
    actions = tuple(replace(a, duration=(3, 5)) if a.name == "start-machine" else a
                    for a in spec.actions)
    scn = compile_scenario(replace(spec, actions=actions))
    s = run(scn, PROMISER)[-1]
    got = {d: is_enabled(scn, s, Step("start_action", WALLE, (("duration", d),)))
           for d in range(2, 7)}
    assert got == {2: False, 3: True, 4: True, 5: True, 6: False}, got
    offered = [st.choice for st in enabled_steps(scn, s) if st.name == "start_action"]
    assert offered == [(("duration", d),) for d in (3, 4, 5)], offered
    ends = apply_step(scn, s, Step("start_action", WALLE, (("duration", 5),))).agents[WALLE].goal
    assert (ends.running, ends.ends_at) == (True, s.now + 6), ends


@pytest.mark.parametrize("now,active", [(9, True), (10, True), (11, False)])
def test_promise_is_active_until_its_valid_at(now: int, active: bool) -> None:
    """WALL-E's READY promise, valid at 10, exists while now <= 10 (docs/cx.md §4.2)."""
    scn = scenario(Options())
    s = replace(run(scn, PROMISER)[-1], now=now)
    got = [(p.atom, p.valid_at) for p in promises(scn, s)]
    want = [(("machine-in-state", ("M1", "READY")), 10)] if active else []
    assert got == want, (now, got)


def test_rejected_goal_retries_its_formulated_sibling() -> None:
    """R2D2 formulated START and CLEAN at once; START is rejected (WALL-E holds M1), so after
    retraction the TRY-ALL retries CLEAN; a completed goal would not."""
    scn = scenario(Options(), starters=("WALL-E", "R2D2"), cleaners=("WALL-E", "R2D2"))
    s = run(scn, PROMISER)[-1]
    s = apply_step(scn, s, Step("formulate_goals", R2D2, (("goal", 2),)))
    assert s.agents[R2D2].goal is not None and s.agents[R2D2].candidates, s.agents[R2D2]
    s = apply_step(scn, s, Step("reject_goal", R2D2))
    s = apply_step(scn, s, Step("retract_goal", R2D2))
    ag = s.agents[R2D2]
    assert (ag.phase, ag.goal, len(ag.candidates)) == (Phase.RETRYING, None, 1), ag
    assert [st.name for st in enabled_steps(scn, s) if st.agent == R2D2] == ["retry_next_child"]


def test_retract_releases_only_the_agents_own_locks() -> None:
    """R2D2's finished goal lists M1 as acquired while WALL-E owns the lock (as after the
    planted take-the-delayed-resource bug): retracting releases R2D2's C2, not WALL-E's M1."""
    scn = scenario(Options())
    s = run(scn, PROMISER + (DEPENDENT, Step("request_locks", R2D2)))[-1]
    g = s.agents[R2D2].goal
    s = set_agent(s, R2D2, goal=replace(g, mode=Mode.FINISHED, outcome=Outcome.FAILED,
                                        acquired=g.acquired | {"M1"}))
    after = apply_step(scn, s, Step("retract_goal", R2D2))
    assert after.locks == {("M1", WALLE)}, (s.locks, after.locks)


# --- the state's values ---------------------------------------------------------------------

def test_modes_are_distinct_and_in_lifecycle_order() -> None:
    """docs/cx.md §2.1's modes, none an alias of another (an alias would merge two modes of
    the lifecycle claim), numbered along the lifecycle as the encoding's mode field is."""
    got = [(m.name, int(m)) for m in Mode]
    want = [(n, i) for i, n in enumerate(("NONE", "FORMULATED", "SELECTED", "EXPANDED",
                                          "COMMITTED", "DISPATCHED", "FINISHED", "EVALUATED",
                                          "RETRACTED"))]
    assert got == want, got
    assert [o.name for o in Outcome] == ["UNKNOWN", "COMPLETED", "FAILED", "REJECTED"]


def test_goal_refs_and_promises_sort_by_agent_slot_and_time() -> None:
    """Traces list promises and goals sorted (proofs/trace.py): both are ordered."""
    refs = [GoalRef(1, 0, 0), GoalRef(0, 1, 5), GoalRef(0, 1, 2)]
    assert sorted(refs) == [GoalRef(0, 1, 2), GoalRef(0, 1, 5), GoalRef(1, 0, 0)], sorted(refs)
    atom = ("p", ())
    ps = [Promise(refs[0], 0, atom, False, 3, False), Promise(refs[1], 1, atom, False, 9, False),
          Promise(refs[1], 0, atom, False, 9, False)]
    assert sorted(ps) == [ps[2], ps[1], ps[0]], sorted(ps)


# --- orphans, the scenario's immutability and defaults --------------------------------------

def test_failed_goal_keeps_its_promises_under_the_planted_bug() -> None:
    """With bug_keep_promises_on_failure WALL-E's failed START leaves READY@10 as an orphan
    (valid at formulation 0 + 10), in the executive and in the encoding alike."""
    scn = scenario(Options(bug_keep_promises_on_failure=True), start_may_fail=True)
    s = run(scn, PROMISER + (Step("start_action", WALLE, (("duration", 4),)),))[-1]
    s = replace(s, now=5)
    fail = Step("fail_action", WALLE)
    after = apply_step(scn, s, fail)
    got = [(p.atom, p.valid_at) for p in after.agents[WALLE].orphans]
    assert got == [(("machine-in-state", ("M1", "READY")), 10)], got
    assert z3_successors(Encoding(scn), s) == set(successors(scn, s))


def test_scenario_slots_cannot_change() -> None:
    """The executive and the encoding share one compiled scenario: its parts are frozen."""
    scn = scenario(Options())
    with pytest.raises(FrozenInstanceError):
        scn.slots[0].lookahead = 99  # type: ignore[misc]


def test_agents_do_not_stall_unless_told() -> None:
    from promisecheck.scenarios.xenonite import xenonite
    scn = xenonite(robots=2, containers=2)
    assert [a.may_stall for a in scn.spec.agents] == [False, False], scn.spec.agents


def test_orphans_of_two_slots_are_told_apart_by_the_encoding() -> None:
    """R2D2 has two slots whose first promises may both become orphans (keys (1, 0), (2, 0)):
    its failed START leaves one, and the encoding's successors are still the executive's."""
    scn = scenario(Options(bug_keep_promises_on_failure=True), start_may_fail=True,
                   starters=("R2D2",), cleaners=("WALL-E", "R2D2"))
    s = run(scn, (Step("formulate_goals", R2D2, (("goal", 1),)), Step("request_locks", R2D2),
                  Step("dispatch_goal", R2D2), Step("start_action", R2D2, (("duration", 4),))))[-1]
    s = replace(s, now=5)
    after = apply_step(scn, s, Step("fail_action", R2D2))
    assert [(p.goal.slot, p.template) for p in after.agents[R2D2].orphans] == [(1, 0)], after
    enc = Encoding(scn)
    assert z3_successors(enc, s) == set(successors(scn, s))
    assert z3_successors(enc, after) == set(successors(scn, after))


def test_retract_keeps_a_later_agents_lock() -> None:
    """The mirror case: WALL-E's finished goal lists C2 while R2D2 owns its lock."""
    scn = scenario(Options())
    s = run(scn, PROMISER + (DEPENDENT, Step("request_locks", R2D2)))[-1]
    g = s.agents[WALLE].goal
    s = set_agent(s, WALLE, goal=replace(g, mode=Mode.FINISHED, outcome=Outcome.COMPLETED,
                                         acquired=g.acquired | {"C2"}))
    after = apply_step(scn, s, Step("retract_goal", WALLE))
    assert ("C2", R2D2) in after.locks and ("M1", WALLE) not in after.locks, after.locks


@pytest.mark.parametrize("semantics,due", [("cx", 16), ("paper", 15)])
def test_next_event_is_a_promise_entering_the_lookahead_window(semantics: str, due: int) -> None:
    """READY promised at 40 enters R2D2's 25 s window at 40 - 25 (+1 s under cx's strict
    test) while R2D2 is formulating; once nobody formulates, only its expiry (41) is due."""
    scn = scenario(Options(semantics=semantics), ready_offset=40)
    s = run(scn, PROMISER)[-1]
    assert s.agents[R2D2].phase == Phase.FORMULATING, s.agents[R2D2]
    assert next_event(scn, s) == due, next_event(scn, s)
    quiet = set_agent(s, R2D2, phase=Phase.ACTIVE)
    assert next_event(scn, quiet) == 41, next_event(scn, quiet)


@pytest.mark.parametrize("semantics,kept", [("cx", True), ("paper", False)])
def test_completed_goal_leaves_its_dni_promise_under_cx(semantics: str, kept: bool) -> None:
    """A do-not-invalidate READY@10 outlives WALL-E's completed START under cx (an orphan until
    it expires), not under paper; the encoding's successors are the executive's."""
    spec = mini_spec("dni", Mini(options=Options(semantics=semantics, locks="atomic")))
    start = spec.goal_classes[0]
    dni = replace(start, promises=tuple(replace(p, dni=True) for p in start.promises))
    scn = compile_scenario(replace(spec, goal_classes=(dni,) + spec.goal_classes[1:]))
    s = run(scn, PROMISER + (Step("start_action", WALLE, (("duration", 4),)),))[-1]
    s = apply_step(scn, replace(s, now=5), Step("finish_action", WALLE))
    after = apply_step(scn, s, Step("complete_goal", WALLE))
    got = [(p.atom, p.valid_at) for p in after.agents[WALLE].orphans]
    assert got == ([(("machine-in-state", ("M1", "READY")), 10)] if kept else []), got
    assert z3_successors(Encoding(scn), s) == set(successors(scn, s))


def _stall_reachable(may_stall: bool | None) -> bool:
    from promisecheck.model.executive import enabled_steps, successors
    from promisecheck.model.scenario import (
        ActionSpec,
        AgentSpec,
        GoalClassSpec,
        PlanSpec,
        PredicateSpec,
        ScenarioSpec,
    )
    agent = AgentSpec("R1", "R1") if may_stall is None else AgentSpec("R1", "R1",
                                                                       may_stall=may_stall)
    spec = ScenarioSpec("no-stall", {"robot": ("R1",)}, (PredicateSpec("q", ()),),
                        (ActionSpec("act1", (), (), (), (1, 1)),),
                        (GoalClassSpec("G1", "G1", (("?r", "robot"),), "(not (q))", None, 0, (), (),
                                       (PlanSpec((("act1", ()),)),)),),
                        (agent,), (), (), "(q)", Options(), horizon=10)
    scn = compile_scenario(spec)
    frontier, seen = [initial_state(scn)], set()
    for _ in range(8):
        nxt = []
        for s in frontier:
            if any(st.name == "stall_agent" for st in enabled_steps(scn, s)):
                return True
            nxt += [t for _, t in successors(scn, s) if t not in seen]
            seen.update(nxt)
        frontier = nxt
    return False


def test_an_agent_spec_without_may_stall_cannot_stall() -> None:
    """The default of AgentSpec.may_stall (the loader always sets it, so only a spec written
    in Python, like the random scenarios', relies on it): within 8 steps an agent told it may
    stall can, one not told cannot."""
    assert _stall_reachable(True)
    assert not _stall_reachable(None)


def test_a_timer_effect_is_due_its_delay_after_the_action_ends() -> None:
    """Dec-2021's start-machine arms the machine timer (READY 16 s after the action ends)."""
    from promisecheck.model.simulate import simulate
    from promisecheck.scenarios.xenonite import xenonite
    scn = xenonite("dec2021", robots=1, containers=1)
    run = simulate(scn, 0, scheduler="effects-first", max_steps=400)
    armed = [(s.now, sorted(s2.timers - s.timers)) for st, s, s2
             in zip(run.steps, run.states, run.states[1:]) if s2.timers - s.timers]
    assert armed, "no timer was armed"
    now, timers = armed[0]
    assert {due for due, _, _ in timers} == {now + 16}, (now, timers)


def test_an_unknown_predicate_in_an_initial_fact_is_named() -> None:
    from promisecheck.model.errors import InputError
    from promisecheck.model.scenario import AgentSpec, ScenarioSpec
    spec = ScenarioSpec("bad-fact", {"robot": ("R1",)}, (), (), (), (AgentSpec("R1", "R1"),),
                        (("nosuch", ("R1",)),), (), "(true)", Options(), horizon=5)
    with pytest.raises(InputError, match="unknown predicate 'nosuch'"):
        compile_scenario(spec)
