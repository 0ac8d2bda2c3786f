"""Planner results and names: statuses, timed steps, validator verdicts, a call's result.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Literal, Mapping, Sequence

from promisecheck.model.errors import InputError, PromisecheckError
from promisecheck.model.scenario import (
    GroundAction,
)
from promisecheck.planning.pddl import (
    number,
)

Status = Literal["plan", "unsolvable_proven", "unsolvable_incomplete", "timeout", "error"]
PLANNERS: tuple[str, ...] = ("kairos", "aries", "tamer")
"""Engines by name; "auto" takes the first of these that supports the problem's kind."""
PLANNER_NAMES: tuple[str, ...] = PLANNERS + ("auto",)
DEFAULT_EPSILON: Mapping[str, Fraction] = {
    "kairos": Fraction(1, 1000), "aries": Fraction(1, 10), "tamer": Fraction(1, 100)}
"""Each planner's separation ε (docs/cx.md §9.2); OPTIC/POPF also use 0.001."""
VALIDATORS: tuple[str, ...] = ("up", "val")
""""up": unified-planning's time-triggered validator; "val": KCL VAL with `-t ε`."""
UP_STATUS: Mapping[str, Status] = {
    "SOLVED_SATISFICING": "plan", "SOLVED_OPTIMALLY": "plan",
    "UNSOLVABLE_PROVEN": "unsolvable_proven", "UNSOLVABLE_INCOMPLETELY": "unsolvable_incomplete",
    "TIMEOUT": "timeout"}
"""unified-planning's PlanGenerationResultStatus → ours; every other status is "error"."""


class PlanningError(PromisecheckError):
    """The planner worker could not be started or broke its protocol."""


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TimedStep:
    """One step of a temporal plan, `start: (name args) [duration]`, times exact."""
    start: Fraction
    name: str
    args: tuple[str, ...]
    duration: Fraction

    def __str__(self) -> str:
        inner = " ".join((self.name,) + self.args)
        return f"{number(self.start)}: ({inner}) [{number(self.duration)}]"


@dataclass(frozen=True)
class ValidatorVerdict:
    """One validator's verdict on one plan; `valid` is None when the validator could not run."""
    validator: str
    valid: bool | None
    message: str = ""


@dataclass(frozen=True)
class PlanResult:
    """A planner call: status, the plan (sequence and schedule), who, how long, why.

    `seconds` is the wall time of the call in the worker (problem parsing and search), or up
    to the kill; `verdicts` are the validators' verdicts on the plan.  An "error" on a plan
    the validators rejected keeps that plan in `actions` and `timed` for inspection."""
    status: Status
    actions: tuple[GroundAction, ...]
    timed: tuple[TimedStep, ...]
    planner: str
    seconds: float
    message: str = ""
    epsilon: Fraction = Fraction(1, 1000)
    verdicts: tuple[ValidatorVerdict, ...] = ()


def check_planner(planner: str) -> str:
    """The planner name, or InputError naming the allowed names."""
    if planner not in PLANNER_NAMES:
        raise InputError(f"unknown planner '{planner}', expected one of "
                         f"{', '.join(PLANNER_NAMES)}", source="planner")
    return planner


def check_validators(validators: Sequence[str]) -> tuple[str, ...]:
    """The validator names, or InputError naming the allowed ones."""
    unknown = [v for v in validators if v not in VALIDATORS]
    if unknown:
        raise InputError(f"unknown validator(s) {', '.join(unknown)}, expected some of "
                         f"{', '.join(VALIDATORS)}", source="planner")
    return tuple(validators)


def epsilon_for(planner: str, epsilon: float | Fraction | str | None) -> Fraction | None:
    """The ε of a call: the given one, else the planner's own (None for "auto": the worker
    decides once it knows the engine)."""
    if epsilon is not None:
        eps = Fraction(str(epsilon))
        if eps <= 0:
            raise InputError(f"epsilon must be > 0, got {epsilon}", source="planner")
        return eps
    return DEFAULT_EPSILON.get(planner)
