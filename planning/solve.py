"""One planner call on a goal's problem, and the sequential schedule the CX runs a plan as.
"""
from __future__ import annotations

import time
from fractions import Fraction
from typing import Mapping, Sequence

from promisecheck.model.errors import InputError
from promisecheck.model.formula import holds
from promisecheck.model.scenario import (
    ActionInstance,
    GroundAction,
    Scenario,
    Slot,
    instantiate_action,
)
from promisecheck.model.state import State
from promisecheck.planning.pddl import (
    Til,
    domain_pddl,
    names_of,
    problem_pddl,
    promise_literals,
    reader_renames,
)
from promisecheck.planning.results import (
    UP_STATUS,
    VALIDATORS,
    PlanResult,
    TimedStep,
    ValidatorVerdict,
    check_planner,
    epsilon_for,
)
from promisecheck.planning.validate import combine, validate_plan
from promisecheck.planning.worker import PlannerProcess

# --------------------------------------------------------------------------------------------
# Planning
# --------------------------------------------------------------------------------------------

def solve_pddl(domain: str, problem: str, planner: str = "kairos", timeout: float = 10.0,
               epsilon: float | Fraction | None = None, validators: Sequence[str] = VALIDATORS,
               renames: Mapping[str, str] | None = None, process: PlannerProcess | None = None,
               kill_grace: float = 1.0) -> PlanResult:
    """Plan PDDL text in a worker subprocess and validate the plan.  The engine gets `timeout`
    itself; the worker is killed `kill_grace` seconds after it.  Names in the result are as
    unified-planning's reader gives them (lower case)."""
    check_planner(planner)
    if timeout <= 0:
        raise InputError(f"timeout must be > 0 seconds, got {timeout}", source="planner")
    eps = epsilon_for(planner, epsilon)
    req = {"domain": domain, "problem": problem, "planner": planner, "timeout": timeout,
           "epsilon": str(eps) if eps is not None else None, "renames": dict(renames or {})}
    own = process is None
    proc = process if process is not None else PlannerProcess()
    t0 = time.monotonic()
    try:
        answer, why = proc.request(req, timeout + kill_grace)
    finally:
        if own:
            proc.close()
    elapsed = time.monotonic() - t0
    if answer is None and why == "timeout":
        return PlanResult("timeout", (), (), planner, elapsed,
                          f"killed after {elapsed:.2f} s (limit {timeout} s + {kill_grace} s)",
                          eps or Fraction(1, 1000))
    if answer is None:
        return PlanResult("error", (), (), planner, elapsed, why, eps or Fraction(1, 1000))
    return plan_result(answer, domain, problem, planner, eps, validators, renames or {})


def plan_result(answer: dict, domain: str, problem: str, planner: str, eps: Fraction | None,
            validators: Sequence[str], renames: Mapping[str, str]) -> PlanResult:
    name = answer.get("planner", planner)
    eps = Fraction(answer["epsilon"]) if answer.get("epsilon") else (eps or Fraction(1, 1000))
    seconds = float(answer.get("seconds", 0.0))
    status = UP_STATUS.get(answer["status"], "error")
    message = answer.get("message", "")
    plan = answer.get("plan")
    if status != "plan":
        why = message if status != "error" else f"{answer['status']}: {message}"
        return PlanResult(status, (), (), name, seconds, why, eps)
    if not isinstance(plan, list):
        return PlanResult("error", (), (), name, seconds,
                          f"{answer['status']} without a usable plan: {plan}", eps)
    back = {new.lower(): old for old, new in renames.items()}
    timed = tuple(TimedStep(Fraction(s), a, tuple(back.get(x, x) for x in args), Fraction(d))
                  for s, a, args, d in plan)
    verdicts = validate_plan(domain, problem, timed, eps, validators, renames)
    ok, why = combine(verdicts)
    actions = in_start_order(timed)
    return PlanResult("plan" if ok else "error", actions, timed, name, seconds,
                      why if not ok else message or why, eps, verdicts)


def in_start_order(timed: Sequence[TimedStep]) -> tuple[GroundAction, ...]:
    """The sequence the CX executes: the plan's actions by start time (ties keep the planner's
    order).  Planners need not list a temporal plan in that order (kairos does not)."""
    return tuple(GroundAction(t.name, t.args) for t in sorted(timed, key=lambda t: t.start))


def _scenario_names(scn: Scenario, result: PlanResult) -> PlanResult:
    """The result with the scenario's spelling of action and object names."""
    names = names_of(scn)

    def fix(x: str) -> str:
        return names.get(x.lower(), x)
    timed = tuple(TimedStep(t.start, fix(t.name), tuple(map(fix, t.args)), t.duration)
                  for t in result.timed)
    actions = in_start_order(timed)
    return PlanResult(result.status, actions, timed, result.planner, result.seconds,
                      result.message, result.epsilon, result.verdicts)


def plan_goal(scn: Scenario, state: State, agent: int, slot: int | Slot,
              planner: str = "kairos", timeout: float = 10.0,
              epsilon: float | Fraction | None = None, validators: Sequence[str] = VALIDATORS,
              process: PlannerProcess | None = None, kill_grace: float = 1.0) -> PlanResult:
    """One planner call of the CX: `agent` expands `slot` in `state` (promises as TILs)."""
    check_planner(planner)
    eps = epsilon_for(planner, epsilon)
    domain, problem = domain_pddl(scn), problem_pddl(scn, state, agent, slot, eps)
    result = solve_pddl(domain, problem, planner, timeout, eps, validators,
                        reader_renames(scn), process, kill_grace)
    return _scenario_names(scn, result)


def sequential_schedule(scn: Scenario, actions: Sequence[ActionInstance | GroundAction],
                        epsilon: float | Fraction, state: State | None = None,
                        agent: int = 0) -> tuple[TimedStep, ...]:
    """The actions one after another with their PDDL durations, each ε after the previous
    one's end, as a plan for the planner's problem (e.g. a plan-library plan).  Given the
    `state`, an action whose condition waits for a promised literal starts ε after that
    literal's TIL (docs/cx.md §9.2); effects count at the action's end, as in the CX."""
    durations = {a.name: Fraction(str(a.pddl_duration)) for a in scn.spec.actions}
    eps, t = Fraction(str(epsilon)), Fraction(0)
    facts, tils = promise_literals(scn, state, agent) if state is not None else (frozenset(), ())
    pending = list(tils)
    out = []
    for act in actions:
        inst = act if isinstance(act, ActionInstance) else instantiate_action(scn, act.name,
                                                                              act.args)
        if state is not None:
            t = _ready_at(inst, facts, pending, t, eps)
        out.append(TimedStep(t, inst.action.name, inst.action.args, durations[inst.action.name]))
        t += durations[inst.action.name]
        if state is not None:
            facts = (_after_tils(facts, pending, t) - inst.deletes) | inst.adds
            pending = [til for til in pending if til.delta >= t]
        t += eps
    return tuple(out)


def _after_tils(facts: frozenset, pending: Sequence[Til], t: Fraction) -> frozenset:
    """The facts once the pending TILs strictly before t have happened."""
    out = set(facts)
    for til in pending:
        if til.delta < t:
            (out.discard if til.negated else out.add)(til.atom)
    return frozenset(out)


def _ready_at(act: ActionInstance, facts: frozenset, pending: Sequence[Til], t: Fraction,
              eps: Fraction) -> Fraction:
    """The earliest start ≥ t at which the action's condition holds (conditions are checked
    before the effects of the same instant): t itself, or ε after a pending TIL."""
    for start in [t] + sorted({til.delta + eps for til in pending if til.delta + eps > t}):
        if holds(act.condition, _after_tils(facts, pending, start)):
            return start
    return t
def validate_goal_plan(scn: Scenario, state: State, agent: int, slot: int | Slot,
                       plan: Sequence[TimedStep], epsilon: float | Fraction,
                       validators: Sequence[str] = VALIDATORS) -> tuple[ValidatorVerdict, ...]:
    """The validators' verdicts on a timed plan for the goal's planning problem."""
    return validate_plan(domain_pddl(scn), problem_pddl(scn, state, agent, slot, epsilon), plan,
                         epsilon, validators, reader_renames(scn))
