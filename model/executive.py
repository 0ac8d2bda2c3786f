"""The reference executive: the CX's goal reasoning with promises as labelled discrete steps.

Every step is written as guard (a separate `can_<step>` function), then effect; whatever the
effect does not mention stays the same (the frame).  `enabled_steps` is built from the very
guards that `apply_step` checks, and the z3 encoding (encodings/transition.py) mirrors each
step under the same name.  docs/steps.md explains the granularity.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Callable, Iterable, Iterator

from promisecheck.model.errors import IllegalStep
from promisecheck.model.formula import Atom, Promised, PromiseView, formulable, holds, promised_times
from promisecheck.model.scenario import (
    ActionInstance,
    Plan,
    Scenario,
    Slot,
    promise_token,
)
from promisecheck.model.state import (
    AgentState,
    Goal,
    GoalRef,
    Mode,
    Outcome,
    Phase,
    Promise,
    State,
    Step,
)
from promisecheck.model.steps import BY_NAME, PROGRESS_STEPS, STEPS, StepKind
from promisecheck.model.til import contradicts

# --------------------------------------------------------------------------------------------
# Views: facts and promises as an agent sees them
# --------------------------------------------------------------------------------------------

def initial_state(scn: Scenario) -> State:
    """Every agent's TRY-ALL is SELECTED at time 0; no goals, promises or locks (docs/xenonite.md §6)."""
    agents = tuple(AgentState(Phase.FORMULATING, 0, -1, frozenset(), None, scn.init_local[i],
                              frozenset()) for i in range(len(scn.agents)))
    return State(0, scn.init_shared, agents, frozenset(), frozenset())


def view(scn: Scenario, s: State, a: int) -> frozenset[Atom]:
    """The agent's fact base: replicated facts, its own local facts, the static facts."""
    return s.shared_facts | s.agents[a].local_facts | scn.agent_static[a]


def promise_anchor(scn: Scenario, g: Goal) -> int:
    """cx: valid-at = formulation time + offset; paper: the promise is made at dispatch."""
    return g.formulated_at if scn.options.semantics == "cx" else g.dispatched_at


def is_promising(scn: Scenario, g: Goal) -> bool:
    """A goal's promises are active while it is DISPATCHED (with the planted bug: already
    from COMMITTED, i.e. issued at formulation)."""
    if scn.options.bug_promises_at_formulation:
        return g.mode in (Mode.COMMITTED, Mode.DISPATCHED)
    return g.mode == Mode.DISPATCHED


def goal_ref(a: int, g: Goal) -> GoalRef:
    return GoalRef(a, g.slot, g.formulated_at)


def promise_stands(scn: Scenario, s: State, a: int, valid_at: int) -> bool:
    """A promise of agent `a` still exists: now ≤ valid-at, or (by-promiser expiry, the CX) its
    promiser is stalled, so nobody removes it and every other agent keeps seeing it."""
    if valid_at >= s.now:
        return True
    return scn.options.promise_expiry == "by-promiser" and s.agents[a].phase == Phase.STALLED


def goal_promises(scn: Scenario, s: State, a: int, g: Goal) -> list[Promise]:
    """The active promises of agent `a`'s goal: one per template, gone once now > valid-at
    (unless `promise_stands` keeps a stalled promiser's)."""
    if not (scn.options.use_promises and is_promising(scn, g)):
        return []
    anchor = g.formulated_at if scn.options.semantics == "cx" else g.dispatched_at
    if anchor < 0:
        anchor = g.formulated_at
    out = []
    for k, t in enumerate(scn.slots[g.slot].promises):
        valid = anchor + t.offset
        if promise_stands(scn, s, a, valid):
            out.append(Promise(goal_ref(a, g), k, t.atom, t.negated, valid, t.dni))
    return out


def promises(scn: Scenario, s: State) -> list[Promise]:
    """Every existing active promise in the canonical order (ties: earlier wins): per agent,
    its goal's promises by template, then its orphans by slot and template."""
    out: list[Promise] = []
    for a, ag in enumerate(s.agents):
        if ag.goal is not None:
            out.extend(goal_promises(scn, s, a, ag.goal))
        out.extend(sorted((p for p in ag.orphans if promise_stands(scn, s, a, p.valid_at)),
                          key=lambda p: (p.goal.slot, p.template)))
    return out


def visible_promises(scn: Scenario, s: State, a: int) -> list[Promise]:
    """Promises agent `a` knows: its own, and if promises are replicated every other one that
    has reached it (`replicated`)."""
    if not scn.options.use_promises:
        return []
    ps = promises(scn, s)
    if scn.options.replicate_promises:
        return [p for p in ps if p.goal.agent == a or replicated(s, p)]
    return [p for p in ps if p.goal.agent == a]


def sharing(s: State, b: int) -> bool:
    """Agent b's DISPATCHED goal has activated its promises but they have not reached the
    other agents yet (latency > 0: asked_at is the activation time, until share_promises)."""
    g = s.agents[b].goal
    return g is not None and g.mode == Mode.DISPATCHED and g.asked_at >= 0


def replicated(s: State, p: Promise) -> bool:
    """Other agents see `p`: an orphan (its goal is over), or its goal is not `sharing`."""
    return p in s.agents[p.goal.agent].orphans or not sharing(s, p.goal.agent)


def ref_key(ref: GoalRef) -> str:
    return f"{ref.slot}#{ref.formulated_at}@{ref.agent}"


def slot_promised(scn: Scenario, s: State, a: int, slot: Slot) -> Promised:
    """sat, From and Until of the slot's precondition in agent `a`'s view."""
    views = [PromiseView(p.atom, p.negated, p.valid_at, ref_key(p.goal))
             for p in visible_promises(scn, s, a)]
    return promised_times(slot.precondition, view(scn, s, a), views, s.now, scn.options.semantics)


def passes_formulation(scn: Scenario, s: State, a: int, slot: Slot) -> bool:
    """The Xenonite formulation rule: bindings hold, and sat_or_promised (docs/cx.md §2.5, §6)."""
    facts = view(scn, s, a)
    if slot.binding is not None and not holds(slot.binding, facts):
        return False
    p = slot_promised(scn, s, a, slot)
    return formulable(p, s.now, slot.lookahead, scn.options.semantics, scn.options.use_promises)


_PASSING: dict[tuple[State, int], frozenset[int]] = {}
_PASSING_FOR: list[Scenario | None] = [None]
PASSING_CACHE_MAX = 100_000
"""passing_slots is memoized per (state, agent) for the scenario asked last (the cache is
emptied when another scenario is asked, or when it holds this many entries).  The successor
function asks it once per slot for the guards and once per formulate_goals effect, and the
deadlock claim asks every guard again; on Xenonite 3 × 5 that was over half of the search's
time (benchmarks/successors.py)."""


def passing_slots(scn: Scenario, s: State, a: int) -> frozenset[int]:
    """The agent's slots that pass the formulation rule in `s` (passes_formulation)."""
    if _PASSING_FOR[0] is not scn:
        _PASSING.clear()
        _PASSING_FOR[0] = scn
    key = (s, a)
    got = _PASSING.get(key)
    if got is None:
        if len(_PASSING) >= PASSING_CACHE_MAX:
            _PASSING.clear()
        got = _PASSING[key] = frozenset(i for i in scn.agent_slots[a]
                                        if passes_formulation(scn, s, a, scn.slots[i]))
    return got


# --------------------------------------------------------------------------------------------
# Committing to a leaf: required resources, delayed set, plan
# --------------------------------------------------------------------------------------------

def _from_refs(scn: Scenario, s: State, a: int, slot: Slot) -> frozenset[GoalRef]:
    """The current goals whose own promises the formula used; an orphan (a do-not-invalidate
    promise that outlived its goal) names no goal to wait for, even while that goal is still
    there, finished, awaiting retraction."""
    p = slot_promised(scn, s, a, slot)
    if p.sat:
        return frozenset()
    keys = {ref_key(q.goal): q.goal for q in visible_promises(scn, s, a)
            if q not in s.agents[q.goal.agent].orphans}
    refs = {keys[k] for k in p.from_goals if k in keys}
    return frozenset(r for r in refs if _is_current(s, r))


def _is_current(s: State, ref: GoalRef) -> bool:
    g = s.agents[ref.agent].goal
    return g is not None and goal_ref(ref.agent, g) == ref


def delayed_resources(scn: Scenario, s: State, a: int, refs: frozenset[GoalRef],
                      slot: Slot) -> frozenset[str]:
    """D ∩ R: base resources of the promising goals that are still dispatched (the RESOURCES
    pseudo-promise, docs/cx.md §3.4), restricted to the slot's own resources."""
    if not (scn.options.promise_resources and refs):
        return frozenset()
    held: set[str] = set()
    for ref in refs:
        g = s.agents[ref.agent].goal
        if g is not None and goal_ref(ref.agent, g) == ref and is_promising(scn, g):
            held |= set(scn.slots[g.slot].resources)
    return frozenset(r for r in slot.resources if r in held)


def required_resources(scn: Scenario, slot: Slot, delayed: frozenset[str]) -> frozenset[str]:
    """cx: PROMISE-r for every r, plus r unless delayed.  paper: promised-r only for delayed r.
    Without promise resources (Dec-2021): exactly R."""
    if not scn.options.promise_resources:
        return frozenset(slot.resources)
    out: set[str] = set()
    for r in slot.resources:
        if scn.options.semantics == "cx" or r in delayed:
            out.add(promise_token(r))
        if r not in delayed:
            out.add(r)
    return frozenset(out)


def choose_plan(scn: Scenario, s: State, a: int, slot: Slot) -> int:
    """The first plan-library entry whose `when` holds and (with `til_planning`) that no
    visible promise's TIL breaks; -1 if none (planning fails)."""
    facts = view(scn, s, a)
    for i, plan in enumerate(slot.plans):
        if (plan.when is None or holds(plan.when, facts)) and not til_breaks(scn, s, a, plan):
            return i
    return -1


def til_breaks(scn: Scenario, s: State, a: int, plan: Plan) -> bool:
    """Some promise agent `a` knows (exactly those planning/pddl.py exports as TILs) promises
    the complement of a literal the plan needs before its deadline (model/til.py,
    docs/cx.md §9.3).  Empty `til_needs` (the option off, or a fixed plan): never."""
    if not plan.til_needs:
        return False
    known = visible_promises(scn, s, a)
    return any(contradicts(n, p.atom, p.negated, p.valid_at, s.now)
               for n in plan.til_needs for p in known)


Expander = Callable[[Scenario, State, int, int], "tuple[ActionInstance, ...] | None"]
"""Goal expansion by a planner: (scenario, state, agent, slot) → the plan, or None if none."""


def commit(scn: Scenario, s: State, a: int, slot_index: int,
           expander: Expander | None = None) -> Goal:
    """FORMULATED → SELECTED, and with latency 0 at once EXPANDED → COMMITTED (or FINISHED
    FAILED without a plan: `fail_planning`).  With latency > 0 the goal stays SELECTED, its
    plan asked for at asked_at = now, until `expand_goal` delivers it."""
    g = select_goal(scn, s, a, slot_index)
    if scn.options.latency > 0:
        return replace(g, asked_at=s.now)
    return expand(scn, s, a, g, expander)


def select_goal(scn: Scenario, s: State, a: int, slot_index: int) -> Goal:
    """The SELECTED goal: from-goals, delayed and required resources are fixed now, at
    formulation (cx.md §3.4); no plan yet."""
    slot = scn.slots[slot_index]
    promised = slot_promised(scn, s, a, slot)
    sat = promised.sat
    promised_from = -1 if sat or promised.from_ is None else promised.from_
    refs = _from_refs(scn, s, a, slot)
    delayed = delayed_resources(scn, s, a, refs, slot)
    burst = s.agents[a].burst_at if s.agents[a].burst_at >= 0 else s.now
    return Goal(slot_index, Mode.SELECTED, Outcome.UNKNOWN, burst, -1, refs, not sat,
                promised_from, required_resources(scn, slot, delayed), frozenset(), delayed, -1,
                0, False, -1, -1, ())


def expand(scn: Scenario, s: State, a: int, g: Goal, expander: Expander | None = None) -> Goal:
    """SELECTED → EXPANDED → COMMITTED with a plan from the plan library (or `expander`) in
    the agent's view now, or FINISHED FAILED when there is none (`fail_planning`)."""
    plan: tuple = ()
    if expander is None:
        variant = choose_plan(scn, s, a, scn.slots[g.slot])
        ok = variant >= 0
    else:
        found = expander(scn, s, a, g.slot)
        variant, ok = -1, found is not None
        plan = found or ()
    mode, outcome = (Mode.COMMITTED, Outcome.UNKNOWN) if ok else (Mode.FINISHED, Outcome.FAILED)
    return replace(g, mode=mode, outcome=outcome, plan_variant=variant, plan=plan, asked_at=-1)


def plan_of(scn: Scenario, g: Goal) -> tuple[ActionInstance, ...]:
    if g.plan_variant < 0:
        return g.plan
    return scn.slots[g.slot].plans[g.plan_variant].actions


def next_action(scn: Scenario, g: Goal) -> ActionInstance | None:
    plan = plan_of(scn, g)
    return plan[g.pos] if g.pos < len(plan) else None


# --------------------------------------------------------------------------------------------
# Guards (one per step; `enabled_steps` and `apply_step` both use these)
# --------------------------------------------------------------------------------------------

def _live(s: State, a: int) -> bool:
    return not s.ended and s.agents[a].phase != Phase.STALLED


def _goal(s: State, a: int, mode: Mode) -> Goal | None:
    g = s.agents[a].goal
    return g if (_live(s, a) and g is not None and g.mode == mode) else None


def can_formulate_goals(scn: Scenario, s: State, a: int, slot: int) -> bool:
    return (_live(s, a) and s.agents[a].phase == Phase.FORMULATING
            and slot in passing_slots(scn, s, a))


def can_expand_goal(scn: Scenario, s: State, a: int) -> bool:
    """A plan was asked for (latency > 0) and has not arrived yet: the goal is SELECTED."""
    return _goal(s, a, Mode.SELECTED) is not None


def _untried(s: State, a: int) -> Goal | None:
    """The COMMITTED goal, before any lock request: nothing acquired, asked for or rejected."""
    g = _goal(s, a, Mode.COMMITTED)
    return g if g is not None and not (g.acquired or g.pending or g.lock_rejected) else None


def can_request_locks(scn: Scenario, s: State, a: int) -> bool:
    """Some mutex is required and every required one is free (cx.md §3.2)."""
    g = _untried(s, a)
    return (g is not None and bool(g.required)
            and all(s.lock_owner(r) is None for r in g.required))


def can_reject_goal(scn: Scenario, s: State, a: int) -> bool:
    """Rejected without trying: a required mutex is already held (D1)."""
    g = _untried(s, a)
    return g is not None and any(s.lock_owner(r) is not None for r in g.required)


def _asked(s: State, a: int, r: str) -> bool:
    g = _goal(s, a, Mode.COMMITTED)
    return g is not None and r in g.pending


def can_grant_lock(scn: Scenario, s: State, a: int, r: str) -> bool:
    """The pending request for `r` is answered first: r is free, so it is granted."""
    return _asked(s, a, r) and s.lock_owner(r) is None


def can_reject_lock(scn: Scenario, s: State, a: int, r: str) -> bool:
    """The pending request for `r` lost the race: r is held (even by this agent), rejected."""
    return _asked(s, a, r) and s.lock_owner(r) is not None


def can_release_on_reject(scn: Scenario, s: State, a: int) -> bool:
    """Every answer has arrived and one of them was a rejection."""
    g = _goal(s, a, Mode.COMMITTED)
    return g is not None and g.lock_rejected and not g.pending


def can_dispatch_goal(scn: Scenario, s: State, a: int) -> bool:
    g = _goal(s, a, Mode.COMMITTED)
    return g is not None and g.required <= g.acquired


def can_share_promises(scn: Scenario, s: State, a: int) -> bool:
    """The dispatched goal's promises are active and not replicated yet (latency > 0)."""
    return _live(s, a) and sharing(s, a)


def can_acquire_delayed(scn: Scenario, s: State, a: int, r: str) -> bool:
    g = _goal(s, a, Mode.DISPATCHED)
    if g is None or r not in g.delayed or r in g.acquired:
        return False
    return scn.options.bug_take_delayed_resource or s.lock_owner(r) is None


def _waiting_action(scn: Scenario, s: State, a: int) -> ActionInstance | None:
    g = _goal(s, a, Mode.DISPATCHED)
    if g is None or g.running:
        return None
    return next_action(scn, g)


def can_start_action(scn: Scenario, s: State, a: int, duration: int) -> bool:
    act = _waiting_action(scn, s, a)
    return (act is not None and act.duration[0] <= duration <= act.duration[1]
            and holds(act.condition, view(scn, s, a)))


def _ended_action(scn: Scenario, s: State, a: int) -> ActionInstance | None:
    g = _goal(s, a, Mode.DISPATCHED)
    if g is None or not g.running or s.now < g.ends_at:
        return None
    return next_action(scn, g)


def can_finish_action(scn: Scenario, s: State, a: int) -> bool:
    return _ended_action(scn, s, a) is not None


def can_fail_action(scn: Scenario, s: State, a: int) -> bool:
    act = _ended_action(scn, s, a)
    return act is not None and act.may_fail


def can_timeout_action(scn: Scenario, s: State, a: int) -> bool:
    act = _waiting_action(scn, s, a)
    g = s.agents[a].goal
    return (act is not None and act.pending_timeout is not None
            and s.now >= g.waiting_since + act.pending_timeout
            and not holds(act.condition, view(scn, s, a)))


def can_complete_goal(scn: Scenario, s: State, a: int) -> bool:
    g = _goal(s, a, Mode.DISPATCHED)
    return g is not None and not g.running and g.pos >= len(plan_of(scn, g))


def can_retract_goal(scn: Scenario, s: State, a: int) -> bool:
    return _goal(s, a, Mode.FINISHED) is not None


def can_retry_next_child(scn: Scenario, s: State, a: int, slot: int) -> bool:
    ag = s.agents[a]
    return _live(s, a) and ag.phase == Phase.RETRYING and slot in ag.candidates


def can_reformulate_maintain(scn: Scenario, s: State, a: int) -> bool:
    ag = s.agents[a]
    return (_live(s, a) and ag.phase == Phase.CYCLE_WAIT
            and s.now > ag.cycle_start + scn.options.reformulate_after)


def can_end_scenario(scn: Scenario, s: State) -> bool:
    return not s.ended and holds(scn.end_condition, s.shared_facts | scn.static)


def can_stall_agent(scn: Scenario, s: State, a: int) -> bool:
    """Failure injection: a robot that may stall breaks down while executing a goal."""
    g = s.agents[a].goal
    return (_live(s, a) and scn.spec.agents[a].may_stall and g is not None
            and g.mode == Mode.DISPATCHED)


def next_event(scn: Scenario, s: State) -> int | None:
    """The earliest time after now at which something can change: an action's end, a pending
    timeout, a promise's expiry or its entry into a lookahead window, a MAINTAIN's
    reformulation, a delayed effect.  None when nothing is ever due again."""
    times = [t for t in _event_times(scn, s) if t > s.now]
    return min(times) if times else None


def _event_times(scn: Scenario, s: State) -> Iterator[int]:
    formulating = any(ag.phase == Phase.FORMULATING for ag in s.agents)
    shift = 1 if scn.options.semantics == "cx" else 0
    for p in promises(scn, s):
        yield p.valid_at + 1
        if formulating:
            for lt in scn.lookaheads:
                yield p.valid_at - lt + shift
    for a, ag in enumerate(s.agents):
        if ag.phase == Phase.STALLED:
            continue
        if ag.phase == Phase.CYCLE_WAIT:
            yield ag.cycle_start + scn.options.reformulate_after + 1
        g = ag.goal
        if g is not None and g.asked_at >= 0:
            yield s.now + 1   # a late answer may arrive in any second up to its deadline
        if g is not None and g.mode == Mode.DISPATCHED:
            act = next_action(scn, g)
            if g.running:
                yield g.ends_at
            elif act is not None and act.pending_timeout is not None:
                yield g.waiting_since + act.pending_timeout
    for due, _, _ in s.timers:
        yield due


def answers_due(scn: Scenario, s: State, a: int) -> bool:
    """What the agent waits for (its plan, its lock answers, its promises' replication) must
    arrive now: now ≥ asked_at + latency, or nothing is asked (asked_at -1: always so with
    latency 0)."""
    g = s.agents[a].goal
    return g is None or g.asked_at < 0 or g.asked_at + scn.options.latency <= s.now


def is_due(scn: Scenario, s: State, st: Step) -> bool:
    """An enabled step of a latent row (model/steps.py) holds time back only at its deadline;
    every other step always does."""
    return not BY_NAME[st.name].latent or answers_due(scn, s, st.agent)


def time_may_advance(scn: Scenario, s: State) -> bool:
    """Not ended, some event is due later, and no urgent step is enabled (of a latent row:
    none that is due)."""
    if s.ended or next_event(scn, s) is None:
        return False
    return not any(st.name in PROGRESS_STEPS and is_due(scn, s, st)
                   for st in discrete_steps(scn, s))


def can_advance_time(scn: Scenario, s: State, to: int) -> bool:
    """Time may advance, and `to` is the next event (the only time it may jump to)."""
    return time_may_advance(scn, s) and to == next_event(scn, s)


# --------------------------------------------------------------------------------------------
# Enabled steps: every row of the step table, each choice of its argument, filtered by its guard
# --------------------------------------------------------------------------------------------

def _choices(scn: Scenario, s: State, a: int | None, kind: StepKind) -> Iterable[object]:
    """The argument values worth asking the guard about, in a fixed order."""
    if kind.arg is None:
        return (None,)
    if kind.arg == "goal":
        # Only the phase's own slots can pass the guard (which is still asked): every slot in
        # FORMULATING, the candidates in RETRYING; same order as sorted(agent_slots).
        ag = s.agents[a]
        if kind.name == "formulate_goals":
            return sorted(scn.agent_slots[a]) if ag.phase == Phase.FORMULATING else ()
        if kind.name == "retry_next_child":
            return sorted(ag.candidates) if ag.phase == Phase.RETRYING else ()
        return sorted(scn.agent_slots[a])
    if kind.arg == "resource":
        g = s.agents[a].goal
        return sorted(g.delayed | g.pending) if g is not None else ()
    if kind.arg == "duration":
        act = _waiting_action(scn, s, a)
        return range(act.duration[0], act.duration[1] + 1) if act is not None else ()
    nxt = next_event(scn, s)
    return (nxt,) if nxt is not None else ()


def _guard_args(kind: StepKind, a: int | None, arg: object) -> tuple:
    return (() if kind.scope == "global" else (a,)) + (() if kind.arg is None else (arg,))


def _make_step(kind: StepKind, a: int | None, arg: object) -> Step:
    choice = () if kind.arg is None else ((kind.arg, arg),)
    return Step(kind.name, a if kind.scope == "agent" else None, choice)


def _steps_of(scn: Scenario, s: State, kind: StepKind, a: int | None) -> Iterator[Step]:
    guard = GUARDS[kind.name]
    for arg in _choices(scn, s, a, kind):
        if guard(scn, s, *_guard_args(kind, a, arg)):
            yield _make_step(kind, a, arg)


def discrete_steps(scn: Scenario, s: State) -> Iterator[Step]:
    """Every enabled step but advance_time: global rows, then each live agent's rows."""
    for kind in STEPS:
        if kind.scope == "global" and kind.name != "advance_time":
            yield from _steps_of(scn, s, kind, None)
    for a in range(len(s.agents)):
        if not _live(s, a):
            continue
        for kind in STEPS:
            if kind.scope == "agent":
                yield from _steps_of(scn, s, kind, a)


def enabled_steps(scn: Scenario, s: State) -> list[Step]:
    """Every labelled step enabled in `s`, in the table's order (time last)."""
    return list(discrete_steps(scn, s)) + list(_steps_of(scn, s, BY_NAME["advance_time"], None))


def is_deadlocked(scn: Scenario, s: State) -> bool:
    """Not final, and no step but stall_agent can ever fire again."""
    return not s.ended and all(st.name == "stall_agent" for st in enabled_steps(scn, s))


def successors(scn: Scenario, s: State) -> list[tuple[Step, State]]:
    return [(st, apply_step(scn, s, st)) for st in enabled_steps(scn, s)]


# --------------------------------------------------------------------------------------------
# Effects
# --------------------------------------------------------------------------------------------

def _set_agent(s: State, a: int, **changes: object) -> State:
    agents = list(s.agents)
    agents[a] = replace(agents[a], **changes)
    return replace(s, agents=tuple(agents))


def _set_goal(s: State, a: int, **changes: object) -> State:
    return _set_agent(s, a, goal=replace(s.agents[a].goal, **changes))


def _release(s: State, a: int, resources: Iterable[str]) -> State:
    rs = set(resources)
    return replace(s, locks=frozenset((r, o) for r, o in s.locks if not (r in rs and o == a)))


def _withdraw_promises(scn: Scenario, s: State, a: int, failed: bool) -> State:
    """drop_promises_of_ended_goal: the goal's promises go, except do-not-invalidate ones,
    which live on until they expire (cx semantics; the paper has no do-not-invalidate)."""
    g = s.agents[a].goal
    keep_all = failed and scn.options.bug_keep_promises_on_failure
    kept = {p for p in goal_promises(scn, s, a, g)
            if keep_all or (p.dni and scn.options.semantics == "cx")}
    if not kept:
        return s
    keys = {(p.goal.slot, p.template) for p in kept}
    old = {p for p in s.agents[a].orphans if (p.goal.slot, p.template) not in keys}
    return _set_agent(s, a, orphans=frozenset(old | kept))


def effect_formulate_goals(scn: Scenario, s: State, a: int, slot: int,
                           expander: Expander | None = None) -> State:
    passing = passing_slots(scn, s, a)
    s = _set_agent(s, a, burst_at=s.now)
    goal = commit(scn, s, a, slot, expander)
    return _set_agent(s, a, phase=Phase.ACTIVE, candidates=passing - {slot}, goal=goal)


def effect_expand_goal(scn: Scenario, s: State, a: int,
                       expander: Expander | None = None) -> State:
    """The plan arrives: expand_goal, commit_goal (or fail_planning)."""
    return _set_agent(s, a, goal=expand(scn, s, a, s.agents[a].goal, expander))


def effect_request_locks(scn: Scenario, s: State, a: int) -> State:
    """Per-mutex (the CX): one request per required mutex, all in flight, none answered yet.
    Atomic (the abstraction): every required mutex acquired at once."""
    g = s.agents[a].goal
    if scn.options.locks == "per-mutex":
        asked = s.now if scn.options.latency > 0 else -1
        return _set_goal(s, a, pending=g.required, asked_at=asked)
    s = replace(s, locks=s.locks | {(r, a) for r in g.required})
    return _set_goal(s, a, acquired=g.required)


def _asked_after(g: Goal, r: str) -> int:
    """The request time stays while another answer is still pending (latency), else -1."""
    return g.asked_at if g.pending - {r} else -1


def effect_grant_lock(scn: Scenario, s: State, a: int, r: str) -> State:
    g = s.agents[a].goal
    s = replace(s, locks=s.locks | {(r, a)})
    return _set_goal(s, a, pending=g.pending - {r}, acquired=g.acquired | {r},
                     asked_at=_asked_after(g, r))


def effect_reject_lock(scn: Scenario, s: State, a: int, r: str) -> State:
    g = s.agents[a].goal
    return _set_goal(s, a, pending=g.pending - {r}, lock_rejected=True,
                     asked_at=_asked_after(g, r))


def effect_release_on_reject(scn: Scenario, s: State, a: int) -> State:
    """resource-locks-lock-rejected-release-acquired-resources, then
    resource-locks-reject-goal-on-rejected-lock: FINISHED REJECTED with nothing held."""
    g = s.agents[a].goal
    s = _release(s, a, g.acquired)
    return _set_goal(s, a, acquired=frozenset(), lock_rejected=False, mode=Mode.FINISHED,
                     outcome=Outcome.REJECTED)


def effect_reject_goal(scn: Scenario, s: State, a: int) -> State:
    if scn.options.bug_reject_to_formulated:
        ag = s.agents[a]
        return _set_agent(s, a, goal=None, phase=Phase.RETRYING,
                          candidates=ag.candidates | {ag.goal.slot})
    return _set_goal(s, a, mode=Mode.FINISHED, outcome=Outcome.REJECTED)


def effect_dispatch_goal(scn: Scenario, s: State, a: int) -> State:
    """DISPATCHED; promises activated; siblings pruned; PROMISE-r of resources already held
    dropped and released; delayed resources requested."""
    g = s.agents[a].goal
    drop = {promise_token(r) for r in scn.slots[g.slot].resources
            if r in g.acquired and promise_token(r) in g.acquired}
    required = (g.required - drop) | g.delayed
    s = _release(s, a, drop)
    s = _set_agent(s, a, candidates=frozenset())
    return _set_goal(s, a, mode=Mode.DISPATCHED, dispatched_at=s.now, required=required,
                     acquired=g.acquired - drop, waiting_since=s.now,
                     asked_at=s.now if shares_late(scn, g.slot) else -1)


def shares_late(scn: Scenario, slot: int) -> bool:
    """With latency > 0 and replicated promises, a dispatched goal of `slot` (one with promise
    templates) reaches the other agents by share_promises, 0..latency seconds later."""
    o = scn.options
    return (o.latency > 0 and o.use_promises and o.replicate_promises
            and bool(scn.slots[slot].promises))


def effect_share_promises(scn: Scenario, s: State, a: int) -> State:
    """share_promise: the goal's active promises are replicated to every other agent."""
    return _set_goal(s, a, asked_at=-1)


def effect_acquire_delayed(scn: Scenario, s: State, a: int, r: str) -> State:
    """The handover: r acquired, then PROMISE-r dropped from required and released."""
    g = s.agents[a].goal
    tok = promise_token(r)
    locks = frozenset((x, o) for x, o in s.locks if x != r) | {(r, a)}
    s = replace(s, locks=locks)
    s = _release(s, a, [tok])
    return _set_goal(s, a, acquired=(g.acquired | {r}) - {tok}, required=g.required - {tok})


def effect_start_action(scn: Scenario, s: State, a: int, duration: int) -> State:
    """RUNNING; in the integer-second loop it ends in second now + d + 1 (docs/xenonite.md §10)."""
    return _set_goal(s, a, running=True, ends_at=s.now + duration + 1)


def _apply_facts(scn: Scenario, s: State, a: int, act: ActionInstance) -> State:
    """All effects at once at the end (docs/cx.md §7.3): deletes, then adds (adds win)."""
    local, shared = s.agents[a].local_facts, s.shared_facts
    dl = {x for x in act.deletes if x[0] in scn.local_preds}
    ds = {x for x in act.deletes if x[0] in scn.shared_preds}
    al = {x for x in act.adds if x[0] in scn.local_preds}
    as_ = {x for x in act.adds if x[0] in scn.shared_preds}
    s = replace(s, shared_facts=frozenset((shared - ds) | as_))
    timers = s.timers | {(s.now + d, atom, v) for d, atom, v in act.timer_effects}
    s = replace(s, timers=frozenset(timers))
    return _set_agent(s, a, local_facts=frozenset((local - dl) | al))


def effect_finish_action(scn: Scenario, s: State, a: int) -> State:
    g = s.agents[a].goal
    s = _apply_facts(scn, s, a, next_action(scn, g))
    return _set_goal(s, a, running=False, ends_at=-1, pos=g.pos + 1, waiting_since=s.now)


def _fail(scn: Scenario, s: State, a: int) -> State:
    s = _withdraw_promises(scn, s, a, failed=True)
    return _set_goal(s, a, mode=Mode.FINISHED, outcome=Outcome.FAILED, running=False, ends_at=-1,
                     asked_at=-1)


def effect_fail_action(scn: Scenario, s: State, a: int) -> State:
    """The action ends EXECUTION-FAILED → FAILED; its goal FINISHED (FAILED, ACTION-FAILED)."""
    return _fail(scn, s, a)


def effect_timeout_action(scn: Scenario, s: State, a: int) -> State:
    """The pending action times out: it and its goal fail (the paper's execution monitoring)."""
    return _fail(scn, s, a)


def effect_complete_goal(scn: Scenario, s: State, a: int) -> State:
    s = _withdraw_promises(scn, s, a, failed=False)
    return _set_goal(s, a, mode=Mode.FINISHED, outcome=Outcome.COMPLETED, asked_at=-1)


def effect_retract_goal(scn: Scenario, s: State, a: int) -> State:
    """evaluate_goal, retract_child, release_resources, delete_goal; then the TRY-ALL retries a
    FORMULATED sibling, or it and the MAINTAIN finish (complete/fail_try_all, finish_maintain)."""
    ag = s.agents[a]
    g = ag.goal
    keep = g.outcome == Outcome.FAILED and scn.options.bug_keep_locks_on_failure
    if not keep:
        s = _release(s, a, g.acquired)
    retry = g.outcome != Outcome.COMPLETED and bool(ag.candidates)
    if retry:
        return _set_agent(s, a, goal=None, phase=Phase.RETRYING)
    return _set_agent(s, a, goal=None, phase=Phase.CYCLE_WAIT, candidates=frozenset())


def effect_retry_next_child(scn: Scenario, s: State, a: int, slot: int,
                            expander: Expander | None = None) -> State:
    goal = commit(scn, s, a, slot, expander)
    ag = s.agents[a]
    return _set_agent(s, a, phase=Phase.ACTIVE, candidates=ag.candidates - {slot}, goal=goal)


def effect_reformulate_maintain(scn: Scenario, s: State, a: int) -> State:
    return _set_agent(s, a, phase=Phase.FORMULATING, cycle_start=s.now, burst_at=-1)


def effect_end_scenario(scn: Scenario, s: State) -> State:
    """D5: every agent deletes all its goals (no lifecycle); the mission is over."""
    agents = tuple(replace(ag, goal=None, candidates=frozenset(), orphans=frozenset())
                   for ag in s.agents)
    return replace(s, agents=agents, locks=frozenset(), ended=True)


def effect_advance_time(scn: Scenario, s: State, to: int) -> State:
    """Time jumps to the next event; expired promises go (expire_promise), due delayed
    effects are applied."""
    facts = set(s.shared_facts)
    for due, atom, value in sorted(s.timers):
        if due <= to:
            (facts.add if value else facts.discard)(atom)
    later = replace(s, now=to)
    agents = tuple(replace(ag, orphans=frozenset(p for p in ag.orphans
                                                 if promise_stands(scn, later, a, p.valid_at)))
                   for a, ag in enumerate(s.agents))
    return replace(s, now=to, shared_facts=frozenset(facts), agents=agents,
                   timers=frozenset(t for t in s.timers if t[0] > to))


def effect_stall_agent(scn: Scenario, s: State, a: int) -> State:
    return _set_agent(s, a, phase=Phase.STALLED)


GUARDS: dict[str, Callable[..., bool]] = {
    "end_scenario": can_end_scenario, "formulate_goals": can_formulate_goals,
    "retry_next_child": can_retry_next_child, "expand_goal": can_expand_goal,
    "request_locks": can_request_locks,
    "reject_goal": can_reject_goal, "grant_lock": can_grant_lock,
    "reject_lock": can_reject_lock, "release_on_reject": can_release_on_reject,
    "dispatch_goal": can_dispatch_goal, "share_promises": can_share_promises,
    "finish_action": can_finish_action, "fail_action": can_fail_action,
    "timeout_action": can_timeout_action, "complete_goal": can_complete_goal,
    "retract_goal": can_retract_goal, "reformulate_maintain": can_reformulate_maintain,
    "acquire_delayed": can_acquire_delayed, "start_action": can_start_action,
    "stall_agent": can_stall_agent, "advance_time": can_advance_time,
}
"""Each row's guard: (scn, s[, agent][, argument]) → enabled."""

EFFECTS: dict[str, Callable[..., State]] = {
    "end_scenario": effect_end_scenario, "formulate_goals": effect_formulate_goals,
    "retry_next_child": effect_retry_next_child, "expand_goal": effect_expand_goal,
    "request_locks": effect_request_locks,
    "reject_goal": effect_reject_goal, "grant_lock": effect_grant_lock,
    "reject_lock": effect_reject_lock, "release_on_reject": effect_release_on_reject,
    "dispatch_goal": effect_dispatch_goal, "share_promises": effect_share_promises,
    "finish_action": effect_finish_action, "fail_action": effect_fail_action,
    "timeout_action": effect_timeout_action, "complete_goal": effect_complete_goal,
    "retract_goal": effect_retract_goal, "reformulate_maintain": effect_reformulate_maintain,
    "acquire_delayed": effect_acquire_delayed, "start_action": effect_start_action,
    "stall_agent": effect_stall_agent, "advance_time": effect_advance_time,
}
"""Each row's effect, with the guard's arguments; the three that may expand a goal also take
the planner `expander`."""

_EXPANDING = frozenset({"formulate_goals", "retry_next_child", "expand_goal"})
_ARG_TYPES = {"goal": int, "duration": int, "to": int, "resource": str}


def _step_args(s: State, step: Step) -> tuple | None:
    """The guard's arguments of a well-formed step (its row's agent and argument), else None."""
    kind = BY_NAME.get(step.name)
    if kind is None or not isinstance(step.choice, tuple):
        return None
    if kind.scope == "global":
        if step.agent is not None:
            return None
    elif not (type(step.agent) is int and 0 <= step.agent < len(s.agents)):
        return None
    want = () if kind.arg is None else (kind.arg,)
    if tuple(k for k, _ in step.choice) != want:
        return None
    arg = step.choice[0][1] if want else None
    if want and type(arg) is not _ARG_TYPES[kind.arg]:
        return None
    return _guard_args(kind, step.agent, arg)


def is_enabled(scn: Scenario, s: State, step: Step) -> bool:
    """The step names a row of the table with its agent and argument, and its guard holds."""
    args = _step_args(s, step)
    return args is not None and GUARDS[step.name](scn, s, *args)


def apply_step(scn: Scenario, s: State, step: Step, expander: Expander | None = None) -> State:
    """The state after `step`; IllegalStep if its guard is false in `s`.  `expander` replaces
    the plan library by a planner (simulation only)."""
    if not is_enabled(scn, s, step):
        raise IllegalStep(f"{step.label(scn.agents)} is not enabled at t={s.now}")
    args = _step_args(s, step)
    if step.name in _EXPANDING:
        return note_achieved(scn, s, EFFECTS[step.name](scn, s, *args, expander))
    return note_achieved(scn, s, EFFECTS[step.name](scn, s, *args))


def _meets_window(until: int, valid_at: int, offset: int) -> bool:
    """A literal in effect from now ≤ valid-at until `until` holds at some time in (made,
    valid-at], made = valid-at − offset: the window is not empty and is reached."""
    return offset > 0 and until > valid_at - offset


def note_achieved(scn: Scenario, s: State, s2: State) -> State:
    """The history monitor of every step s → s2 (not an effect: it runs after each one).  A
    goal that is the same in both records the templates whose promise exists in s with its
    literal in effect in its agent's view while the time from s.now to s2.now meets (made,
    valid-at] (s.now ≤ valid-at, s2.now > made, made < valid-at).  Goal.achieved is what
    the promises_achieved claim reads."""
    for a, ag in enumerate(s.agents):
        g, g2 = ag.goal, s2.agents[a].goal
        if g is None or g2 is None or goal_ref(a, g) != goal_ref(a, g2):
            continue
        facts = view(scn, s, a)
        got = {p.template for p in goal_promises(scn, s, a, g)
               if (p.atom in facts) != p.negated and s.now <= p.valid_at
               and _meets_window(s2.now, p.valid_at, scn.slots[g.slot].promises[p.template].offset)}
        if not got <= g2.achieved:
            s2 = _set_goal(s2, a, achieved=g2.achieved | got)
    return s2
