"""The simulator: runs a scenario under a seeded scheduler and records the trace."""
from __future__ import annotations

import random
import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Callable, Iterator

from promisecheck.model.executive import (
    apply_step,
    enabled_steps,
    goal_ref,
    initial_state,
    is_deadlocked,
    promises,
)
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import GoalRef, Mode, Outcome, State, Step
from promisecheck.model.steps import BY_NAME

Chooser = Callable[[list[Step]], Step]


class RunStatus(StrEnum):
    """How a simulation ended.  The last two are limits of the run, not of the scenario: the
    makespan of a run stopped by them is unknown."""
    RUNNING = "running"
    COMPLETED = "completed"
    DEADLOCK = "deadlock"
    TIME_BOUND = "time bound"        # the scenario's (or the caller's) time bound was reached
    STEP_BOUND = "step bound"        # max_steps steps were taken
    BUDGET = "time budget"           # budget seconds of wall-clock time were used


STOPPED_BY_LIMIT = (RunStatus.STEP_BOUND, RunStatus.BUDGET)


@dataclass
class Run:
    """A path of the executive: states[i] --steps[i]--> states[i+1].  `status` is a
    RunStatus for simulated runs; a drawn counterexample carries its own text."""
    scenario: Scenario
    states: list[State]
    steps: list[Step]
    status: RunStatus | str = RunStatus.RUNNING
    planning: list[dict] = field(default_factory=list)

    @property
    def final(self) -> State:
        return self.states[-1]

    @property
    def makespan(self) -> int | None:
        """Seconds from the first TRY-ALL (time 0) to the end of the scenario."""
        for st, s in zip(self.steps, self.states):
            if st.name == "end_scenario":
                return s.now
        return None


def weighted_chooser(rng: random.Random) -> Chooser:
    """Uniform over steps, except that failure injection is rare (stall 2 %, fail 1 in 4)."""
    def choose(steps: list[Step]) -> Step:
        weights = [0.02 if st.name == "stall_agent" else 0.33 if st.name == "fail_action"
                   else 1.0 for st in steps]
        return rng.choices(steps, weights)[0]
    return choose


EFFECTS_FIRST = ("finish_action", "fail_action", "complete_goal", "retract_goal", "end_scenario")


def effects_first_chooser(rng: random.Random) -> Chooser:
    """Within one second, actions that end apply their effects (and their goals finish)
    before other agents react: the executor's timers fire at the start of the loop.  Model
    checking explores every order; this scheduler is for measuring makespans."""
    weighted = weighted_chooser(rng)

    def choose(steps: list[Step]) -> Step:
        first = [st for st in steps if st.name in EFFECTS_FIRST]
        return weighted(first or steps)
    return choose


CX_PHASE: dict[str, int] = {"end_scenario": 3, "finish_action": 2, "fail_action": 2,
                            "stall_agent": 0, "advance_time": 0}
"""Where a step falls in one second of the `cx` scheduler, earliest first (docs/cx.md §13):
the end check (3); the executor's timers end actions and their effects apply (2); the agents'
goal reasoning (1, not listed); time advances (0)."""
CX_SALIENCE: dict[str, int] = {"formulate_goals": 500, "retract_goal": -1}
"""The CX's salience of a step's rules within one agent (0, the default, not listed): the
formulation rules' 500 (Xenonite's SALIENCE-GOAL-FORMULATE, above expand_compound) and
evaluation's -1 (the lowest, docs/cx.md §2.3)."""
NEVER_CHOSEN_BY_CX = frozenset({"fail_action", "stall_agent"})
"""Failure injection: the `cx` scheduler runs the nominal mission."""


def goal_priority(scn: Scenario, slot: int) -> float:
    """The priority of the slot's goal class (the CX goal's `priority`, default 10.0)."""
    cls = scn.slots[slot].cls
    return next(g.priority for g in scn.spec.goal_classes if g.name == cls)


def cx_chooser(scn: Scenario) -> Chooser:
    """The CX's own choice (docs/cx.md §13), deterministic.  Largest first: the step's phase
    of the second (CX_PHASE); recency: the agent that acted last, so each agent runs its
    reactions to quiescence, else the first agent in scenario order; the rule's salience
    (CX_SALIENCE); the goal of highest class priority, then the most recently formulated (a
    burst formulates in slot order, so the last slot); the first step `enabled_steps` lists
    (the shortest duration, resources in name order).  Failure injection is never chosen.
    With `latency` > 0 the asynchronous answers (lock answers, plans, promise replication)
    arrive at their deadline, latency seconds after the request."""
    last_acted: dict[int, int] = {}
    count = [0]
    late = scn.options.latency > 0

    def phase(st: Step) -> int:
        """With latency, an answer (a latent row) comes last, after time: while time may still
        advance the answer is not due, so it arrives at its deadline, latency seconds late."""
        if late and BY_NAME[st.name].latent:
            return -1
        return CX_PHASE.get(st.name, 1)

    def rank(indexed: tuple[int, Step]) -> tuple:
        i, st = indexed
        agent = -1 if st.agent is None else st.agent
        return (phase(st), last_acted.get(agent, -1), -agent,
                CX_SALIENCE.get(st.name, 0), _goal_rank(scn, st), -i)

    def choose(steps: list[Step]) -> Step:
        nominal = [st for st in steps if st.name not in NEVER_CHOSEN_BY_CX] or steps
        _, step = max(enumerate(nominal), key=rank)
        count[0] += 1
        if step.agent is not None:
            last_acted[step.agent] = count[0]
        return step
    return choose


def _goal_rank(scn: Scenario, st: Step) -> tuple[float, int]:
    """A goal choice's rank, larger first: its class's priority, then the later slot."""
    if st.choice and st.choice[0][0] == "goal":
        slot = st.choice[0][1]
        return (goal_priority(scn, slot), slot)
    return (0.0, 0)


DEFAULT_MAX_STEPS = 200_000


SCHEDULERS = ("effects-first", "random", "cx")


def make_chooser(scn: Scenario, scheduler: str, seed: int) -> Chooser:
    """The chooser a scheduler name stands for (SCHEDULERS)."""
    if scheduler == "cx":
        return cx_chooser(scn)
    rng = random.Random(seed)
    return effects_first_chooser(rng) if scheduler == "effects-first" else weighted_chooser(rng)


def simulate(scn: Scenario, seed: int = 0, *, max_steps: int = DEFAULT_MAX_STEPS,
             time_bound: int | None = None, chooser: Chooser | None = None,
             stepper: Callable[[Scenario, State, Step], State] = apply_step,
             start: State | None = None, scheduler: str = "random",
             budget: float | None = None) -> Run:
    """Run until the scenario ends, deadlocks, or a bound is hit: `time_bound` (scenario
    seconds, default the horizon), `max_steps` steps, or `budget` seconds of wall-clock time
    (checked between steps).  `scheduler` is "random" (uniform over enabled steps),
    "effects-first", or "cx" (the CX's own conflict resolution; the seed is not used)."""
    choose = chooser or make_chooser(scn, scheduler, seed)
    bound = scn.spec.horizon if time_bound is None else time_bound
    deadline = None if budget is None else time.monotonic() + budget
    s = start if start is not None else initial_state(scn)
    run = Run(scn, [s], [])
    for _ in range(max_steps):
        if s.ended:
            run.status = RunStatus.COMPLETED
            return run
        if deadline is not None and time.monotonic() >= deadline:
            run.status = RunStatus.BUDGET
            return run
        steps = enabled_steps(scn, s)
        progress = [st for st in steps if st.name != "stall_agent"]
        if not progress:
            run.status = RunStatus.DEADLOCK
            return run
        step = choose(steps)
        if step.name == "advance_time" and dict(step.choice)["to"] > bound:
            run.status = RunStatus.TIME_BOUND
            return run
        s = stepper(scn, s, step)
        run.steps.append(step)
        run.states.append(s)
    run.status = RunStatus.COMPLETED if s.ended else RunStatus.STEP_BOUND
    return run


# --------------------------------------------------------------------------------------------
# Goal intervals (for timelines and reports)
# --------------------------------------------------------------------------------------------

@dataclass
class GoalInterval:
    ref: GoalRef
    agent: str
    label: str
    family: str
    formulated: int
    dispatched: int | None = None
    finished: int | None = None
    outcome: str = "UNKNOWN"
    promise_based: bool = False


def goal_intervals(run: Run) -> list[GoalInterval]:
    """Every leaf goal that was committed to, with its formulation, dispatch and end times."""
    scn = run.scenario
    seen: dict[GoalRef, GoalInterval] = {}
    for s in run.states:
        for a, ag in enumerate(s.agents):
            g = ag.goal
            if g is None:
                continue
            ref = goal_ref(a, g)
            slot = scn.slots[g.slot]
            iv = seen.setdefault(ref, GoalInterval(ref, scn.agents[a], slot.name, slot.family,
                                                   g.formulated_at))
            iv.promise_based = iv.promise_based or g.promise_based
            if g.mode == Mode.DISPATCHED and iv.dispatched is None:
                iv.dispatched = s.now
            if g.mode == Mode.FINISHED and iv.finished is None:
                iv.finished = s.now
                iv.outcome = Outcome(g.outcome).name
    return sorted(seen.values(), key=lambda iv: (iv.formulated, iv.agent))


def promise_intervals(run: Run) -> Iterator[tuple[str, str, int, int]]:
    """(agent, literal, first seen, valid-at) for every promise that became visible."""
    first: dict[tuple, int] = {}
    info: dict[tuple, tuple[str, str, int]] = {}
    for s in run.states:
        for p in promises(run.scenario, s):
            key = (p.goal, p.template)
            first.setdefault(key, s.now)
            lit = f"{'not ' if p.negated else ''}({p.atom[0]} {' '.join(p.atom[1])})"
            info[key] = (run.scenario.agents[p.goal.agent], lit, p.valid_at)
    for key, t0 in first.items():
        agent, lit, valid = info[key]
        yield agent, lit, t0, valid


def summary(run: Run) -> dict:
    """The numbers a person asks for first."""
    ivs = goal_intervals(run)
    return {"scenario": run.scenario.name, "status": run.status, "makespan": run.makespan,
            "steps": len(run.steps), "final_time": run.final.now,
            "goals": len(ivs), "completed": sum(iv.outcome == "COMPLETED" for iv in ivs),
            "promise_based": sum(iv.promise_based for iv in ivs),
            "deadlocked": is_deadlocked(run.scenario, run.final)}
