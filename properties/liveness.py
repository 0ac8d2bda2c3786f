"""The liveness claims ("every wait ends"), each stated once, on abstract states
(model/abstraction.py), under weak fairness per agent and for time.

A liveness claim is violated by a *fair lasso*: a reachable cycle of abstract states on which
something waits forever.  Each claim says, per state, what is waiting (`waiting(scn, s)`: a
set of keys; the same key in every state of the cycle means the same wait goes on), and a
cycle is fair when every agent that has a step enabled (stall_agent excepted: failure
injection is optional) in every state of the cycle takes one on it, and time advances on it
if it can advance in every state of it.  Precisely, for a cycle C:
  fair(C) ⇔ ∀ agent b: (∀ s ∈ C: b has an enabled step ≠ stall_agent in s) ⇒ some edge of C
            is a step of b; and (∀ s ∈ C: advance_time enabled in s) ⇒ some edge of C is
            advance_time.
- goals_finish: every dispatched goal eventually finishes, unless its agent stalls — the key
  (agent, goal slot, formulation time) of each DISPATCHED goal of a live agent.
- waits_end: every pending action eventually starts or times out — the key (agent, goal slot,
  formulation time, plan position) of each action that waits to start.
- no_livelock: the team does not go on forever without completing or failing any goal — the
  one key "team" in every state that has not ended, lost on an edge after which some goal is
  newly COMPLETED or FAILED; the cycle must also keep trying (contain a formulation, retry or
  rejection): a team that idles forever because nothing can be formulated is not busy, and
  goals_finish, waits_end and deadlock_freedom judge what it leaves undone.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Hashable

from promisecheck.model.executive import next_action
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import Mode, Outcome, Phase, State, Step


@dataclass(frozen=True)
class LivenessClaim:
    name: str
    doc: str
    waiting: Callable[[Scenario, State], frozenset[Hashable]]
    """What waits in an (abstract) state."""
    ends: Callable[[State, Step, State], bool]
    """The edge ends every wait (no_livelock: a goal completed or failed on it)."""
    busy: frozenset[str] = frozenset()
    """Steps of which the cycle must contain one (no_livelock: the team keeps trying)."""

    def describe(self, scn: Scenario, key: Hashable) -> str:
        if key == "team":
            return "the team goes on forever without completing or failing any goal"
        a, slot = key[0], key[1]
        what = f"{scn.slots[slot].name}@{scn.agents[a]}"
        if self.name == "waits_end":
            act = next_action_name(scn, slot, key[3])
            return f"{act} of {what} waits forever: it never starts or times out"
        return f"{what} is dispatched forever: it never finishes"


def next_action_name(scn: Scenario, slot: int, pos: int) -> str:
    for plan in scn.slots[slot].plans:
        if pos < len(plan.actions):
            return str(plan.actions[pos].action)
    return f"action {pos}"


def _dispatched(scn: Scenario, s: State) -> frozenset[Hashable]:
    return frozenset((a, ag.goal.slot, ag.goal.formulated_at) for a, ag in enumerate(s.agents)
                     if ag.goal is not None and ag.goal.mode == Mode.DISPATCHED
                     and ag.phase != Phase.STALLED)


def _pending(scn: Scenario, s: State) -> frozenset[Hashable]:
    out = set()
    for a, ag in enumerate(s.agents):
        g = ag.goal
        if (g is not None and g.mode == Mode.DISPATCHED and ag.phase != Phase.STALLED
                and not g.running and next_action(scn, g) is not None):
            out.add((a, g.slot, g.formulated_at, g.pos))
    return frozenset(out)


def _team(scn: Scenario, s: State) -> frozenset[Hashable]:
    return frozenset() if s.ended else frozenset({"team"})


def _finished(s: State) -> frozenset[tuple[int, int]]:
    return frozenset((a, ag.goal.slot) for a, ag in enumerate(s.agents) if ag.goal is not None
                     and ag.goal.mode == Mode.FINISHED
                     and ag.goal.outcome in (Outcome.COMPLETED, Outcome.FAILED))


def _goal_ended(s: State, step: Step, s2: State) -> bool:
    return bool(_finished(s2) - _finished(s))


def _never(s: State, step: Step, s2: State) -> bool:
    return False


LIVENESS: dict[str, LivenessClaim] = {
    "goals_finish": LivenessClaim("goals_finish", "every dispatched goal eventually finishes, "
                                  "unless its agent stalls", _dispatched, _never),
    "waits_end": LivenessClaim("waits_end", "every pending action eventually starts or times "
                               "out", _pending, _never),
    "no_livelock": LivenessClaim("no_livelock", "the team does not go on forever without "
                                 "completing or failing any goal", _team, _goal_ended,
                                 frozenset({"formulate_goals", "retry_next_child", "reject_goal"})),
}
LIVENESS_PROPERTIES: tuple[str, ...] = tuple(LIVENESS)

__all__ = ["LIVENESS", "LIVENESS_PROPERTIES", "LivenessClaim"]
