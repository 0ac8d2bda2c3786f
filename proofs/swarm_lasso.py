"""Liveness on simulated missions: `--liveness swarm`, for scenarios whose abstract state graph
is too large for the explicit lasso search (proofs/lasso.py).

The swarm's missions (proofs/swarm.py: seeds, schedulers, failure rates) are run on the
executive.  A mission that comes back to an abstract state (model/abstraction.py: times
relative to now) it visited before has closed a cycle of the abstract graph: its prefix up to
that visit and the cycle from there are a lasso.  It counts as a violation when
`lasso_violation` accepts it — a wait of the claim goes on in every state of the cycle, no
edge of the cycle ends it, and the cycle is weakly fair — and the mission's steps replay on the
executive to the same states (proofs/replay.py).  For each repeat the most recent visit is
tried first (the shortest cycle), then the first.  A mission that stops in a state where no
step is enabled (and the scenario has not ended) is a lasso whose cycle is that state alone.

What it does not say: no lasso on the missions sampled is "unknown", never "holds"; the
depth of such a verdict is 0 (nothing was searched exhaustively).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from promisecheck.model.abstraction import abstract_state
from promisecheck.model.executive import enabled_steps
from promisecheck.model.scenario import Scenario
from promisecheck.model.simulate import Run
from promisecheck.model.state import State, Step
from promisecheck.proofs.lasso import lasso_violation
from promisecheck.proofs.replay import expect_states, replay_steps
from promisecheck.proofs.swarm import DEFAULT_MISSION_STEPS, Mission, missions, simulate_mission
from promisecheck.proofs.verdict import INTERRUPTED, UNKNOWN, VIOLATED, Counterexample, Verdict
from promisecheck.properties.liveness import LIVENESS

MAX_TRIES_PER_MISSION = 200
"""lasso_violation calls one mission may make (each costs its cycle's length)."""
MAX_CYCLE = 300
"""The longest cycle tried, in steps."""


@dataclass(frozen=True)
class MissionReport:
    """One line of progress: the mission, its length, how it ended, cycles closed so far."""
    mission: Mission
    steps: int
    status: str
    cycles: int
    seconds: float
    open: list[str]


@dataclass(frozen=True)
class Lasso:
    """states[loop:] is the cycle: the last state returns, in abstract time, to states[loop]."""
    states: list[State]
    steps: list[Step]
    loop: int
    message: str


def lassos_on(scn: Scenario, run: Run, names: list[str], deadline: float | None = None
              ) -> tuple[dict[str, Lasso], int, str]:
    """The first accepted lasso of each property on the run, the cycles the run closed, and
    the last reason a closed cycle was not accepted.  A cycle is tried only when it is at most
    MAX_CYCLE steps long and some wait of the claim goes on through all of its states (the
    cheap half of lasso_violation, from the run's abstract states computed once)."""
    first: dict[State, int] = {}
    last: dict[State, int] = {}
    abstract: list[State] = []
    waiting: dict[str, list[frozenset]] = {n: [] for n in names}
    found: dict[str, Lasso] = {}
    cycles, tries, why_not = 0, 0, ""
    for j, s in enumerate(run.states):
        if deadline is not None and time.monotonic() >= deadline:
            break
        a = abstract_state(scn, s)
        abstract.append(a)
        for n in names:
            waiting[n].append(LIVENESS[n].waiting(scn, a))
        if a in first:
            cycles += 1
            for loop in dict.fromkeys((last[a], first[a])):
                if j - loop > MAX_CYCLE:
                    continue
                for name in [n for n in names if n not in found]:
                    if not frozenset.intersection(*waiting[name][loop:j + 1]):
                        continue
                    if tries >= MAX_TRIES_PER_MISSION:
                        return found, cycles, why_not or "too many cycles to try on one mission"
                    tries += 1
                    msg, why = lasso_violation(scn, name, run.states[:j + 1], run.steps[:j], loop)
                    if msg:
                        found[name] = Lasso(run.states[:j + 1], run.steps[:j], loop, msg)
                    else:
                        why_not = why or why_not
            if len(found) == len(names):
                break
        else:
            first[a] = j
        last[a] = j
    end = len(run.states) - 1
    if (len(found) < len(names) and not run.states[end].ended
            and not enabled_steps(scn, run.states[end])):
        cycles += 1   # a run that stops with no step enabled stays there forever
        for name in [n for n in names if n not in found]:
            msg, why = lasso_violation(scn, name, run.states, run.steps, end)
            if msg:
                found[name] = Lasso(run.states, run.steps, end, msg)
            else:
                why_not = why or why_not
    return found, cycles, why_not


def swarm_liveness(scn: Scenario, properties: tuple[str, ...], budget: float | None = None,
                   max_missions: int | None = None, mission_steps: int = DEFAULT_MISSION_STEPS,
                   progress: Callable[[MissionReport], None] | None = None) -> dict[str, Verdict]:
    """Fair lassos of each liveness property on simulated missions (module docstring), until
    each has one, the budget runs out or `max_missions` missions are done."""
    t0 = time.monotonic()
    deadline = None if budget is None else t0 + budget
    open_ = list(properties)
    verdicts: dict[str, Verdict] = {}
    done, cycles, rejected = 0, 0, ""
    stop = "the missions asked for are done"
    try:
        for mission in missions(max_missions):
            if deadline is not None and time.monotonic() >= deadline:
                stop = f"time budget of {budget:g} s ran out"
                break
            run = simulate_mission(scn, mission, mission_steps, deadline)
            done += 1
            found, closed, why_not = lassos_on(scn, run, open_, deadline)
            cycles += closed
            rejected = why_not or rejected
            for name, lasso in found.items():
                again = replay_steps(scn, lasso.steps, expect_states(lasso.states, "the mission"))
                if again.mismatch:
                    rejected = f"{name}: the mission does not replay: {again.mismatch}"
                    continue
                msg = lasso.message   # as replay re-derives it from the trace
                verdicts[name] = Verdict(name, VIOLATED, len(lasso.steps), msg,
                                         Counterexample(name, lasso.steps, lasso.states, msg,
                                                        lasso.loop),
                                         seconds=time.monotonic() - t0)
                open_.remove(name)
            if progress:
                progress(MissionReport(mission, len(run.steps), str(run.status), cycles,
                                       time.monotonic() - t0, list(open_)))
            if not open_:
                break
    except KeyboardInterrupt:
        stop = INTERRUPTED
    note = f"; the last closed cycle not accepted: {rejected}" if rejected else ""
    for name in open_:
        verdicts[name] = Verdict(
            name, UNKNOWN, 0, f"{stop}: no fair lasso on {done} simulated missions of up to "
            f"{mission_steps} steps ({cycles} cycles closed; sampled, not exhaustive){note}",
            seconds=time.monotonic() - t0)
    return {name: verdicts[name] for name in properties}


__all__ = ["swarm_liveness", "lassos_on", "MissionReport", "Lasso", "MAX_TRIES_PER_MISSION", "MAX_CYCLE"]
