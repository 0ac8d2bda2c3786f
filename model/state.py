"""The executive's state: small frozen dataclasses, hashable, so states can be compared,
stored in sets and mapped one-to-one onto the z3 encoding's variables."""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from promisecheck.model.formula import Atom


class Mode(IntEnum):
    """Goal modes of the CX (docs/cx.md §2.1); NONE = no goal (not yet made, or deleted)."""
    NONE = 0
    FORMULATED = 1
    SELECTED = 2
    EXPANDED = 3
    COMMITTED = 4
    DISPATCHED = 5
    FINISHED = 6
    EVALUATED = 7
    RETRACTED = 8


class Outcome(IntEnum):
    UNKNOWN = 0
    COMPLETED = 1
    FAILED = 2
    REJECTED = 3


class Phase(IntEnum):
    """Where an agent's goal tree is (MAINTAIN → TRY-ALL → one leaf at a time)."""
    FORMULATING = 0  # TRY-ALL SELECTED: leaves are formulated when their test passes
    ACTIVE = 1       # the TRY-ALL is committed to one leaf (the agent's goal)
    RETRYING = 2     # the committed leaf was rejected or failed; FORMULATED siblings remain
    CYCLE_WAIT = 3   # the MAINTAIN is EVALUATED and waits to be reformulated
    STALLED = 4      # failure injection: the agent stopped and does nothing any more


@dataclass(frozen=True, order=True)
class GoalRef:
    """One goal instance: agent, slot and formulation time (unique, as CX goal ids are)."""
    agent: int
    slot: int
    formulated_at: int


@dataclass(frozen=True)
class Goal:
    """The leaf goal an agent's TRY-ALL is committed to.

    `plan_variant` indexes the slot's plan library; -1 means `plan` came from a planner.
    `waiting_since` is when the next action became next (for the pending timeout).
    `pending` are the mutexes asked for and not yet answered, `lock_rejected` says an answer
    was a rejection (per-mutex locks, cx.md §3.2; always empty/false with atomic locks).
    `asked_at` is, with `Options.latency` > 0, when the goal's outstanding asynchronous
    request went out: its plan while SELECTED, its lock requests while any is pending, the
    replication of its promises while DISPATCHED; the answer is due by asked_at + latency.
    -1 when nothing is outstanding (always with latency 0).
    `achieved` is a history (ghost) field for the promises_achieved claim: the templates whose
    literal was in effect in the agent's view in some state in which the promise existed.
    """
    slot: int
    mode: Mode
    outcome: Outcome
    formulated_at: int
    dispatched_at: int
    from_goals: frozenset[GoalRef]
    promise_based: bool
    promised_from: int      # From of the precondition at commit (-1: none / satisfied)
    required: frozenset[str]
    acquired: frozenset[str]
    delayed: frozenset[str]
    plan_variant: int
    pos: int
    running: bool
    ends_at: int
    waiting_since: int
    plan: tuple = ()
    pending: frozenset[str] = frozenset()
    lock_rejected: bool = False
    achieved: frozenset[int] = frozenset()
    asked_at: int = -1


@dataclass(frozen=True, order=True)
class Promise:
    """A promise as every agent sees it (only promises that exist; see executive.promises)."""
    goal: GoalRef
    template: int
    atom: Atom
    negated: bool
    valid_at: int
    dni: bool
    active: bool = True


@dataclass(frozen=True)
class AgentState:
    phase: Phase
    cycle_start: int
    burst_at: int
    candidates: frozenset[int]
    goal: Goal | None
    local_facts: frozenset[Atom]
    orphans: frozenset[Promise]


@dataclass(frozen=True)
class State:
    now: int
    shared_facts: frozenset[Atom]
    agents: tuple[AgentState, ...]
    locks: frozenset[tuple[str, int]]   # (resource, owning agent)
    timers: frozenset[tuple[int, Atom, bool]]  # (due, atom, value): delayed effects (Dec-2021)
    ended: bool = False

    def lock_owner(self, resource: str) -> int | None:
        for r, a in self.locks:
            if r == resource:
                return a
        return None


@dataclass(frozen=True)
class Step:
    """A labelled step: the executive's step name, the acting agent, and the choice made."""
    name: str
    agent: int | None = None
    choice: tuple[tuple[str, object], ...] = ()

    def arg(self, key: str) -> object:
        return dict(self.choice)[key]

    def label(self, agents: tuple[str, ...] | None = None) -> str:
        named = agents is not None and self.agent is not None and 0 <= self.agent < len(agents)
        who = "" if self.agent is None else (agents[self.agent] if named else str(self.agent))
        ch = ", ".join(f"{k}={v}" for k, v in self.choice)
        inner = ", ".join(x for x in (who, ch) if x)
        return f"{self.name}({inner})"
