"""Abstract time: states that behave the same are equal, so a run that goes on forever
returns to a state it was in before (a lasso), although `now` only grows.

`abstract_state` makes every time of a state relative to `now` and caps it at ±(C + 1), where
C is the largest constant the executive compares a time difference with (promise offsets,
lookaheads, action durations + 1, pending timeouts, the MAINTAIN wait + 1, the latency).  A goal
reference's formulation time keeps its identity only as "is the referenced goal still its
agent's current goal", the one thing the steps read from it.  Why this is exact for the
liveness properties (properties/liveness.py) is in docs/liveness.md; tests/test_liveness.py
checks it on random scenarios: shifting a state in time, or changing a time beyond the cap,
leaves the abstraction of every successor the same.  The per-mutex lock fields of a goal
(`pending`, `lock_rejected`) and the `achieved` history hold no times, so they are kept as
they are.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Callable

from promisecheck.model.errors import PromisecheckError
from promisecheck.model.executive import goal_ref
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import AgentState, Goal, GoalRef, Promise, State, Step

NO_TIME = None
"""A time the executive holds as -1 ("none")."""


def time_cap(scn: Scenario) -> int:
    """C + 1: beyond this distance from now, no guard or effect tells two times apart."""
    acts = [act for s in scn.slots for p in s.plans for act in p.actions]
    consts = [t.offset for s in scn.slots for t in s.promises] + list(scn.lookaheads)
    consts += [act.duration[1] + 1 for act in acts] + [act.pending_timeout or 0 for act in acts]
    consts += [d for act in acts for d, _, _ in act.timer_effects]
    consts.append(scn.options.reformulate_after + 1)
    consts.append(scn.options.latency)
    return max([abs(c) for c in consts] + [1]) + 1


def _rel(t: int, now: int, cap: int) -> int | None:
    if t < 0:
        return NO_TIME
    return max(-cap, min(cap, t - now))


def abstract_state(scn: Scenario, s: State) -> State:
    """`s` with times relative to now and capped; `now` itself becomes 0."""
    cap = time_cap(scn)
    agents = tuple(_agent(s, a, ag, cap) for a, ag in enumerate(s.agents))
    timers = frozenset((_rel(due, s.now, cap), atom, v) for due, atom, v in s.timers)
    return replace(s, now=0, agents=agents, timers=timers)


def _agent(s: State, a: int, ag: AgentState, cap: int) -> AgentState:
    orphans = frozenset(replace(p, goal=_ref(s, p.goal, cap), valid_at=_rel(p.valid_at, s.now, cap))
                        for p in ag.orphans)
    return replace(ag, cycle_start=_rel(ag.cycle_start, s.now, cap),
                   burst_at=_rel(ag.burst_at, s.now, cap),
                   goal=None if ag.goal is None else _goal(s, ag.goal, cap), orphans=orphans)


def _goal(s: State, g: Goal, cap: int) -> Goal:
    return replace(g, formulated_at=_rel(g.formulated_at, s.now, cap),
                   dispatched_at=_rel(g.dispatched_at, s.now, cap),
                   from_goals=frozenset(_ref(s, r, cap) for r in g.from_goals),
                   promised_from=_rel(g.promised_from, s.now, cap),
                   ends_at=_rel(g.ends_at, s.now, cap),
                   waiting_since=_rel(g.waiting_since, s.now, cap),
                   asked_at=_rel(g.asked_at, s.now, cap))


def _ref(s: State, ref: GoalRef, cap: int) -> GoalRef:
    """A reference keeps agent and slot; its time becomes 1 if it names the agent's current
    goal, else 0 (an old instance)."""
    g = s.agents[ref.agent].goal
    current = g is not None and goal_ref(ref.agent, g) == ref
    return GoalRef(ref.agent, ref.slot, int(current))


def abstract_step(s: State, step: Step) -> Step:
    """advance_time's target becomes the jump's length; other steps stay as they are."""
    if step.name != "advance_time":
        return step
    return replace(step, choice=(("to", int(step.arg("to")) - s.now),))


def concrete_step(s: State, step: Step) -> Step:
    """The inverse of `abstract_step` at the concrete state `s`."""
    if step.name != "advance_time":
        return step
    return replace(step, choice=(("to", s.now + int(step.arg("to"))),))


# ---------------------------------------------------------------- the same, executable
MAX_OLD = 64
"""How many distinct old times a shifted state may hold (they go below base − window)."""


def _goal_times(g: Goal) -> list[int]:
    return [g.formulated_at, g.dispatched_at, g.promised_from, g.ends_at, g.waiting_since,
            g.asked_at] + [r.formulated_at for r in g.from_goals]


def times_of(s: State) -> set[int]:
    """Every time the state stores (now included), without the "no time" value −1."""
    out = {s.now} | {due for due, _, _ in s.timers}
    for ag in s.agents:
        out |= {ag.cycle_start, ag.burst_at}
        for p in ag.orphans:
            out |= {p.goal.formulated_at, p.valid_at}
        if ag.goal is not None:
            out |= set(_goal_times(ag.goal))
    out.discard(-1)
    return out


def shifted_state(s: State, window: int, base: int) -> State:
    """`abstract_state`'s idea as a state the executive can run on (proofs/timeshift.py): every
    time shifted so that now is `base`; a time within `window` seconds of now keeps its exact
    distance, the older ones only their order (the newest old time goes to base − window − 1,
    the next to one below, …), so unlike `abstract_state` no two old times become equal.
    `base` must exceed window + MAX_OLD so that every time stays at least 0."""
    times = times_of(s)
    if any(t < -1 for t in times):
        raise PromisecheckError(f"a state with a negative time cannot be shifted: {sorted(times)}")
    old = sorted((t for t in times if s.now - t > window), reverse=True)
    if len(old) > MAX_OLD:
        raise PromisecheckError(f"{len(old)} distinct times older than {window} s in one "
                                f"state (at most {MAX_OLD} are kept apart)")
    where = {t: base - window - 1 - rank for rank, t in enumerate(old)}

    def f(t: int) -> int:
        if t == -1:
            return -1
        return where.get(t, base + (t - s.now))
    if all(f(t) == t for t in times):
        return s
    return mapped_times(s, f)


def mapped_times(s: State, f: Callable[[int], int]) -> State:
    """`s` with every time t it stores replaced by f(t) (−1 included: f decides)."""
    def ref(r: GoalRef) -> GoalRef:
        return replace(r, formulated_at=f(r.formulated_at))

    def promise(p: Promise) -> Promise:
        return replace(p, goal=ref(p.goal), valid_at=f(p.valid_at))

    def goal(g: Goal | None) -> Goal | None:
        if g is None:
            return None
        return replace(g, formulated_at=f(g.formulated_at), dispatched_at=f(g.dispatched_at),
                       promised_from=f(g.promised_from), ends_at=f(g.ends_at),
                       waiting_since=f(g.waiting_since), asked_at=f(g.asked_at),
                       from_goals=frozenset(ref(r) for r in g.from_goals))

    def agent(ag: AgentState) -> AgentState:
        return replace(ag, cycle_start=f(ag.cycle_start), burst_at=f(ag.burst_at),
                       goal=goal(ag.goal), orphans=frozenset(promise(p) for p in ag.orphans))
    return replace(s, now=f(s.now), agents=tuple(agent(ag) for ag in s.agents),
                   timers=frozenset((f(d), x, v) for d, x, v in s.timers))


__all__ = ["abstract_state", "abstract_step", "concrete_step", "time_cap", "NO_TIME",
           "shifted_state", "mapped_times", "times_of", "MAX_OLD"]
