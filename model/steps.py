"""The one table of steps: every layer (the executive's dispatch, the encoding's step cases and
selector, traces, the stateful test) iterates `STEPS`.

A row says what a step is, not how it works: its name (the same word in every layer and in
docs/steps.md), whether one agent takes it or the system does, the kind of its one argument,
whether it is urgent (time may advance only when no urgent step is enabled), and whether it
is *latent*: an asynchronous answer that may arrive up to `Options.latency` seconds after its
request, so it is urgent only once that deadline is now (`executive.is_due`,
`Encoding.due`); with latency 0 a latent row is as urgent as any other.  Adding a
step is one row here plus its guard and effect in each layer (`can_<name>`/`effect_<name>`
in model/executive.py, `guard_<name>`/`effect_<name>` in encodings/transition.py);
tests/test_steps.py fails when a layer lacks one.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Scope = Literal["agent", "global"]
ArgKind = Literal["goal", "duration", "resource", "to"]


@dataclass(frozen=True)
class StepKind:
    """One row: `arg` is the key of the step's one choice (None: it takes none)."""
    name: str
    scope: Scope
    arg: ArgKind | None
    urgent: bool
    doc: str
    latent: bool = False


STEPS: tuple[StepKind, ...] = (
    StepKind("end_scenario", "global", None, True, "the end condition holds: the mission is over"),
    StepKind("formulate_goals", "agent", "goal", True,
             "the TRY-ALL formulates its passing leaves and commits to one"),
    StepKind("retry_next_child", "agent", "goal", True,
             "after a rejected or failed leaf, commit to a FORMULATED sibling"),
    StepKind("expand_goal", "agent", None, True,
             "latency: the plan asked for at selection arrives; COMMITTED (none: FAILED)",
             latent=True),
    StepKind("request_locks", "agent", None, True,
             "ask for every required mutex (atomic locks: acquire them all at once)"),
    StepKind("reject_goal", "agent", None, True, "a required resource is held: REJECTED"),
    StepKind("dispatch_goal", "agent", None, True,
             "DISPATCHED: promises issued, delayed resources requested"),
    StepKind("share_promises", "agent", None, True,
             "latency: the dispatched goal's promises reach the other agents", latent=True),
    StepKind("finish_action", "agent", None, True, "the running action ends; its effects apply"),
    StepKind("fail_action", "agent", None, True, "the running action ends FAILED; the goal fails"),
    StepKind("timeout_action", "agent", None, True,
             "the pending action waited past its timeout; the goal fails"),
    StepKind("complete_goal", "agent", None, True, "the plan is done: COMPLETED"),
    StepKind("retract_goal", "agent", None, True,
             "evaluate, release and delete the FINISHED goal"),
    StepKind("reformulate_maintain", "agent", None, True,
             "the MAINTAIN's wait is over: formulate again"),
    StepKind("grant_lock", "agent", "resource", True,
             "per-mutex locks: one pending request is answered granted (the mutex was free)",
             latent=True),
    StepKind("reject_lock", "agent", "resource", True,
             "per-mutex locks: one pending request is answered rejected (the mutex is held)",
             latent=True),
    StepKind("release_on_reject", "agent", None, True,
             "per-mutex locks: every answer is in, one was a rejection: release all, REJECTED"),
    StepKind("acquire_delayed", "agent", "resource", True,
             "the handover: a delayed resource is acquired, its PROMISE-r released"),
    StepKind("start_action", "agent", "duration", True,
             "the next action starts, taking the chosen duration"),
    StepKind("stall_agent", "agent", None, False,
             "failure injection: the agent stops for good"),
    StepKind("advance_time", "global", "to", False, "time jumps to the next event"),
)
"""In the order `enabled_steps` lists them: global urgent rows first, then each agent's rows,
then time."""

BY_NAME: dict[str, StepKind] = {k.name: k for k in STEPS}
STEP_NAMES: tuple[str, ...] = tuple(k.name for k in STEPS)
PROGRESS_STEPS: tuple[str, ...] = tuple(k.name for k in STEPS if k.urgent)
"""Urgent steps: time may advance only when none of them is enabled (a latent one: none
whose deadline is due)."""
LATENT_STEPS: tuple[str, ...] = tuple(k.name for k in STEPS if k.latent)
"""Answers that may be late by up to Options.latency seconds (urgent at their deadline)."""


def step_kind(name: str) -> StepKind:
    """The row of `name`; KeyError names the known steps."""
    try:
        return BY_NAME[name]
    except KeyError:
        raise KeyError(f"unknown step {name!r}; expected one of {', '.join(STEP_NAMES)}") from None


__all__ = ["STEPS", "BY_NAME", "STEP_NAMES", "PROGRESS_STEPS", "LATENT_STEPS", "StepKind", "step_kind"]
