"""The executive's `Expander` backed by a planner, and writing a goal's PDDL files.

The CX expands a leaf goal by one planner call on the agent's own problem: promises are
timed initial literals, the planner's first plan is reduced to its action sequence, start
times and durations are discarded (docs/planning.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Collection, Sequence

from promisecheck.model.errors import InputError
from promisecheck.model.executive import choose_plan
from promisecheck.model.scenario import (
    ActionInstance,
    GroundAction,
    Scenario,
    Slot,
    instantiate_action,
)
from promisecheck.model.state import State
from promisecheck.planning.pddl import (
    domain_pddl,
    goal_class,
    problem_pddl,
    resolve_slot,
)
from promisecheck.planning.results import (
    VALIDATORS,
    check_planner,
    check_validators,
    epsilon_for,
)
from promisecheck.planning.solve import plan_goal
from promisecheck.planning.worker import PlannerProcess

# --------------------------------------------------------------------------------------------
# The expander
# --------------------------------------------------------------------------------------------

def default_pruned_actions(scn: Scenario) -> frozenset[str]:
    """Actions removed from planner plans, as the scenario declares them (`planner-prune`):
    Apr-2022 Xenonite deletes `start-machine` (docs/xenonite.md §5.3, docs/cx.md §7.1)."""
    return frozenset(scn.spec.planner_prune)


@dataclass
class PlannerExpander:
    """The executive's `Expander` backed by a planner.

    The CX executes the temporal plan as a SEQUENCE in the planner's output order and
    ignores its start times and durations; so does this expander.  No plan (unsolvable,
    timeout, error, or a plan the validators reject) returns None: the goal fails planning.
    A goal class without objective (START-MACHINE) gets its fixed plan from the library.
    """
    planner: str = "kairos"
    timeout: float = 10.0
    epsilon: float | Fraction | None = None
    record: list | None = None
    validators: Sequence[str] = VALIDATORS
    prune: Collection[str] | None = None
    kill_grace: float = 1.0
    process: PlannerProcess = field(default_factory=PlannerProcess)

    def __post_init__(self) -> None:
        check_planner(self.planner)
        epsilon_for(self.planner, self.epsilon)
        check_validators(self.validators)

    def __call__(self, scn: Scenario, s: State, a: int, slot_index: int
                 ) -> tuple[ActionInstance, ...] | None:
        slot = resolve_slot(scn, a, slot_index)
        if goal_class(scn, slot).objective is None:
            return self._fixed(scn, s, a, slot)
        result = plan_goal(scn, s, a, slot, self.planner, self.timeout, self.epsilon,
                           self.validators, self.process, self.kill_grace)
        pruned = default_pruned_actions(scn) if self.prune is None else frozenset(self.prune)
        plan = result.actions if result.status == "plan" else ()
        kept = [g for g in plan if g.name not in pruned]
        self._note(scn, s, a, slot, result.planner, result.status, result.seconds, kept,
                   [str(g) for g in plan if g.name in pruned], result.message)
        if result.status != "plan":
            return None
        return tuple(instantiate_action(scn, g.name, g.args) for g in kept)

    def _fixed(self, scn: Scenario, s: State, a: int, slot: Slot
               ) -> tuple[ActionInstance, ...] | None:
        variant = choose_plan(scn, s, a, slot)
        plan = slot.plans[variant].actions if variant >= 0 else None
        self._note(scn, s, a, slot, "plan-library", "fixed" if plan is not None else "no plan",
                   0.0, [x.action for x in plan or ()], [], "")
        return plan

    def _note(self, scn: Scenario, s: State, a: int, slot: Slot, planner: str, status: str,
              seconds: float, actions: Sequence[GroundAction], pruned: Sequence[str],
              message: str) -> None:
        if self.record is not None:
            self.record.append({"agent": scn.agents[a], "goal": slot.name, "planner": planner,
                                "status": status, "seconds": seconds,
                                "actions": [str(g) for g in actions], "time": s.now,
                                "pruned": list(pruned), "message": message})

    def close(self) -> None:
        self.process.close()

    def __enter__(self) -> "PlannerExpander":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def make_expander(planner: str = "kairos", timeout: float = 10.0,
                  epsilon: float | Fraction | None = None, record: list | None = None, *,
                  validators: Sequence[str] = VALIDATORS, prune: Collection[str] | None = None,
                  kill_grace: float = 1.0, process: PlannerProcess | None = None
                  ) -> PlannerExpander:
    """The `Expander` for `commit`/`apply_step`: plans with `planner` in a reused worker
    subprocess (killed `kill_grace` s after `timeout`), validates with `validators`, prunes
    `prune` (default: `default_pruned_actions`), and appends one dict per call to `record`:
    agent, goal, planner, status, seconds, actions (executed ones), time, pruned, message.
    `process` shares a worker between expanders (default: a worker of its own)."""
    return PlannerExpander(planner, timeout, epsilon, record, tuple(validators), prune,
                           kill_grace, process if process is not None else PlannerProcess())


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------

def write_pddl(scn: Scenario, state: State, agent: int, slot: int | Slot,
               directory: str | Path, overwrite: bool = False,
               epsilon: float | Fraction | None = None) -> tuple[Path, Path]:
    """Write domain.pddl and problem.pddl into `directory`; InputError rather than replace
    an existing file unless `overwrite`."""
    folder = Path(directory)
    texts = {folder / "domain.pddl": domain_pddl(scn),
             folder / "problem.pddl": problem_pddl(scn, state, agent, slot, epsilon)}
    if not overwrite:
        for path in texts:
            if path.exists():
                raise InputError(f"{path} exists; not overwriting it (use overwrite=True)",
                                 source=str(path))
    folder.mkdir(parents=True, exist_ok=True)
    for path, text in texts.items():
        with open(path, "w" if overwrite else "x") as f:
            f.write(text)
    return tuple(texts)  # type: ignore[return-value]
